"""Typical section (Lin 1993 ch. 2, app. A) against the thesis's printed numbers and closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wingtunnel.model.registry import load_model
from wingtunnel.model.typical_section import TypicalSectionModel, TypicalSectionParameters

# Appendix A, "Unsteady Aerodynamic Coefficients" (printed values; the garbled lag lift coefficient of the
# alpha-rate lag is 2 pi (1/2 - a)(-0.4544) by the pattern of its moment partner, value not printed).
APPENDIX_A = {
    "L_hdd": math.pi, "M_hdd": -0.6283, "L_add": 0.6283, "L_bdd": 0.0132, "M_bdd": -0.0087,
    "L_a": 2 * math.pi, "M_a": 1.8850, "L_ad": 7.5398, "M_ad": -0.8796, "L_bd": 0.4974, "M_bd": -0.1583,
    "L_hd": 2 * math.pi, "M_hd": 1.8850, "L_b": 2.487, "M_b": -0.3339,
    "Llag_hd": -2.8551, "Mlag_hd": -0.8565, "Mlag_ad": -0.5996, "Llag_bd": -0.1517, "Mlag_bd": -0.0455,
    "Llag_a": -2.8551, "Mlag_a": -0.8565, "Llag_b": -1.1301, "Mlag_b": -0.3390,
    "L_xi": -0.087, "M_xi": -0.146,
}


def _model(**kw: object) -> TypicalSectionModel:
    return TypicalSectionModel(TypicalSectionParameters(**kw))  # type: ignore[arg-type]


@pytest.mark.parametrize("key", sorted(APPENDIX_A))
def test_coefficients_match_appendix_a(key: str) -> None:
    c = _model().aero_coefficients()
    assert c[key] == pytest.approx(APPENDIX_A[key], abs=6e-4)


def test_cm_alpha_ddot_printed_and_theodorsen() -> None:
    assert _model(cm_alpha_ddot="as_printed").aero_coefficients()["M_add"] == pytest.approx(-0.2670, abs=1e-4)
    # Theodorsen (NACA 496): -pi (1/8 + a^2)
    assert _model().aero_coefficients()["M_add"] == pytest.approx(-math.pi * (0.125 + 0.04), rel=1e-12)


def test_steady_matrices_are_eq_2_4() -> None:
    U = 1.71
    q = U ** 2 / (20 * math.pi * 0.25)
    M = np.array([[4.0, 0.8], [0.8, 1.0]])
    K = np.array([[0.04 / 0.25, q * 2 * math.pi], [0.0, 1 - q * 1.885]])
    f = np.array([[1, 0, -q * 2.487, -q * -0.087], [0, 1, q * -0.3339, q * -0.146]])
    ss = load_model("typical-section").state_space(U)
    assert ss.A[2:, :2] == pytest.approx(-np.linalg.solve(M, K), abs=2e-3)
    assert ss.B[2:, :] == pytest.approx(np.linalg.solve(M, f), abs=2e-3)
    assert ss.input_names == ["strain_bending", "strain_torsion", "te_flap", "le_flap"]
    assert ss.disturbance_names == ["gust_aoa"]
    assert {"plunge", "pitch", "perf_plunge", "perf_pitch"} <= set(ss.output_names)
    C = ss.C[ss.output_index(["perf_plunge", "perf_pitch"])]
    assert C[:, :2] == pytest.approx(np.diag([1 / 0.406, 1 / 0.282]))


def test_divergence_and_reversal_speeds_section_2_3() -> None:
    m = _model()
    assert m.divergence_speed() == pytest.approx(2.88, rel=0.01)
    assert m.reversal_speed() == pytest.approx(2.40, rel=0.01)


def _first_unstable(model: TypicalSectionModel, lo: float, hi: float) -> float:
    def unstable(U: float) -> bool:
        return bool(np.linalg.eigvals(model.state_space(U).A).real.max() > 1e-7)
    assert not unstable(lo) and unstable(hi)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if unstable(mid) else (mid, hi)
    return hi


def _eq_2_8_speed() -> float:
    # eq. 2.8 by hand with the appendix A values: roots p^2 become complex when B^2 = 4 A C
    x, R2, mu, wh, CLa, CMa = 0.2, 0.25, 20.0, 0.2, 2 * math.pi, 1.885
    A = 1 - x * x / R2
    qs = np.roots([(CLa * x + CMa) ** 2, -2 * (wh ** 2 + 1) * (CLa * x + CMa) + 4 * A * wh ** 2 * CMa,
                   (wh ** 2 + 1) ** 2 - 4 * A * wh ** 2])
    q = min(r.real for r in qs if r.real > 0)
    return math.sqrt(q * mu * math.pi * R2)


def test_steady_flutter_speed_is_eq_2_8() -> None:
    u_eq28 = _eq_2_8_speed()
    m = _model()
    assert m.steady_flutter_speed() == pytest.approx(u_eq28, rel=2e-3)
    assert _first_unstable(m, 1.5, 2.5) == pytest.approx(u_eq28, rel=2e-3)
    # the text says 1.90; eq. 2.8 with appendix A gives 1.96 (documented, not tuned)
    assert u_eq28 == pytest.approx(1.964, abs=0.002)
    assert abs(u_eq28 - 1.90) / 1.90 < 0.04


@pytest.mark.parametrize("n_speeds,max_speed", [(100, 3.5), (200, 3.5), (400, 3.5), (1000, 3.5),
                                                (400, 2.5), (400, 5.0), (400, 8.0)])
def test_flutter_analysis_finds_eq_2_8_on_any_sweep_grid(n_speeds: int, max_speed: float) -> None:
    # the plunge mode sits at omega_h / omega_alpha = 0.2 in the section's time tau = omega_alpha t (0.032
    # "Hz" of the sweep): a dimensional 0.05 Hz floor on the structural branches dropped it, and the
    # analysis then followed the pitch branch alone. Past the coalescence the two branches are mirror
    # images, so which one of them the tracking called "pitch" (the stable or the unstable root) depended
    # on rounding, i.e. on the grid: 200 or 1000 speeds, or a sweep to 5 or 8, reported divergence.
    from wingtunnel.cli.flutter import analyse

    out, res, _ = analyse(load_model("typical-section"), max_speed=max_speed, n_speeds=n_speeds)
    assert out["first_instability"] == "flutter"
    assert out["flutter_speed_nondim"] == pytest.approx(_eq_2_8_speed(), abs=2e-4)
    assert out["coalescing_modes"] == [1, 2]
    assert res.sweep is not None and len(res.sweep.oscillatory_branches()) == 2


def test_unsteady_model_structure_and_servo() -> None:
    ss = load_model("typical-section", {"aero": "unsteady"}).state_space(1.71)
    assert ss.n_states == 9
    m = _model(aero="unsteady")
    ev = np.linalg.eigvals(m.state_space(0.0).A)
    servo = ev[np.argmax(np.abs(ev))]
    # eq. 2.27: omega^2 = 4900, 2 zeta omega = 98.994
    assert abs(servo) ** 2 == pytest.approx(4900.0, rel=1e-6)
    assert -2 * servo.real == pytest.approx(98.994, rel=1e-4)
    # in vacuo (mu -> infinity) plunge/pitch frequencies equal the structural ones of eq. 2.8 at q = 0
    ev = np.linalg.eigvals(_model(aero="unsteady", mass_ratio=1e12).state_space(0.0).A)
    w = np.sort(np.abs(ev.imag[(ev.imag > 0) & (np.abs(ev) < 10)]))
    p2 = np.roots([1 - 0.04 / 0.25, 0.04 + 1, 0.04])
    assert w == pytest.approx(np.sort(np.sqrt(-p2.real)), rel=1e-6)


def test_unsteady_static_response_equals_steady() -> None:
    # at DC the lag states vanish and the servo gain is one: same static plunge/pitch response to the flap
    U = 1.5
    for_dc = []
    for aero in ("steady", "unsteady"):
        ss = _model(aero=aero).state_space(U)
        dc = -ss.C @ np.linalg.solve(ss.A, ss.B)
        for_dc.append(dc[:2, :])
    assert for_dc[1] == pytest.approx(for_dc[0], rel=1e-8, abs=1e-10)


def test_unsteady_flutter_above_steady() -> None:
    # aerodynamic damping of the full unsteady model delays flutter beyond the steady coalescence speed
    m = _model(aero="unsteady")
    u = _first_unstable(m, 1.5, 2.6)
    assert 1.964 < u < 2.8867
