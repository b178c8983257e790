"""Flutter/divergence search on small systems with closed-form answers."""

from __future__ import annotations

import numpy as np
import pytest

from wingtunnel.model.analysis import eigen_sweep, find_instabilities, track_eigenvalues
from wingtunnel.model.statespace import NamedStateSpace, Signal


class Toy:
    """Oscillator with damping c0 - k V (flutter at V = c0/k, frequency w) plus a spring k_d - V^2."""

    name = "toy"
    config_hash = "0"
    speed_unit = "m/s"

    def __init__(self, k_div: float = 900.0, c0: float = 2.0, k: float = 0.1, w: float = 20.0) -> None:
        self.k_div, self.c0, self.k, self.w = k_div, c0, k, w

    def state_space(self, airspeed_m_s: float, *, stopper_position: float = 0.0,
                    air_density_kg_m3: float | None = None) -> NamedStateSpace:
        V = airspeed_m_s
        c = self.c0 - self.k * V
        A = np.zeros((4, 4))
        A[0, 1] = 1.0
        A[1, 0], A[1, 1] = -self.w**2, -c
        A[2, 3] = 1.0
        A[3, 2], A[3, 3] = -(self.k_div - V**2), -1.0
        sig = tuple(Signal(f"x{i}", "m") for i in range(4))
        return NamedStateSpace(A=A, B=np.zeros((4, 0)), G=np.zeros((4, 0)), C=np.zeros((0, 4)),
                               D=np.zeros((0, 0)), states=sig, inputs=(), disturbances=(), outputs=())

    def natural_frequencies_hz(self, *, stopper_position: float = 0.0) -> np.ndarray:
        return np.array([self.w / (2 * np.pi)])


def test_flutter_first() -> None:
    r = find_instabilities(Toy(), max_speed_m_s=100.0)  # type: ignore[arg-type]
    assert r.first_instability == "flutter"
    assert r.flutter_speed_m_s == pytest.approx(20.0, abs=0.011)
    assert r.flutter_frequency_hz == pytest.approx(20.0 / (2 * np.pi), rel=1e-3)
    assert r.divergence_speed_m_s == pytest.approx(30.0, abs=0.011)


def test_divergence_first() -> None:
    r = find_instabilities(Toy(k_div=100.0), max_speed_m_s=100.0)  # type: ignore[arg-type]
    assert r.first_instability == "divergence"
    assert r.divergence_speed_m_s == pytest.approx(10.0, abs=0.011)


def test_none() -> None:
    r = find_instabilities(Toy(k=0.0, k_div=1e6), max_speed_m_s=100.0)  # type: ignore[arg-type]
    assert r.first_instability == "none" and r.flutter_speed_m_s is None and r.divergence_speed_m_s is None
    assert r.to_json()["first_instability"] == "none"


def test_tracking_follows_crossing_branches() -> None:
    # two branches crossing in imaginary part keep their identity
    rows = [np.array([1j * (10 - t), 1j * (5 + t)]) for t in np.linspace(0, 10, 41)]
    tr = track_eigenvalues(rows)
    assert np.allclose(tr[:, 0].imag, [r[1].imag for r in rows]) or np.allclose(tr[-1].imag, [15.0, 0.0])
    assert np.all(np.abs(np.diff(tr.imag, axis=0)) < 0.3)


def test_sweep_data(wing_ch5) -> None:  # type: ignore[no-untyped-def]
    sw = eigen_sweep(wing_ch5, np.linspace(1.0, 60.0, 60))
    assert sw.eigenvalues.shape == (60, 17)
    branches = sw.oscillatory_branches()
    assert len(branches) >= 5
    f0 = sw.frequency_hz[0, branches[:3]]
    assert f0 == pytest.approx(wing_ch5.natural_frequencies_hz()[:3], rel=0.05)  # air adds a little mass
    assert np.all(sw.damping_ratio[5, branches] > 0)


@pytest.mark.parametrize("kind,fiber,sweep",
                         [("plate", 30.0, -30.0), ("plate", 15.0, 0.0), ("wing", 0.0, 0.0)])
def test_divergence_by_det_sign_equals_static_divergence(kind: str, fiber: float, sweep: float) -> None:
    from wingtunnel.model.wing import WingModel

    m = WingModel({"model": kind, "fiber_deg": fiber, "sweep_deg": sweep})
    r = find_instabilities(m, max_speed_m_s=150.0, keep_sweep=False)
    static = m.divergence_speed_m_s()
    assert static is not None and r.divergence_speed_m_s == pytest.approx(static, abs=0.011)


def test_post_flutter_root_split_is_not_divergence() -> None:
    from wingtunnel.model.wing import WingModel

    m = WingModel({"model": "wing", "fiber_deg": -45.0, "sweep_deg": 0.0})
    assert m.divergence_speed_m_s() is None  # wash-out: no static divergence
    r = find_instabilities(m, max_speed_m_s=150.0, keep_sweep=False)
    assert r.first_instability == "flutter" and r.divergence_speed_m_s is None


def test_no_flutter_from_real_roots_after_divergence() -> None:
    # plate, forward sweep + aft fiber: diverges at ~8 m/s; the real roots later join into slow complex
    # pairs, which must not be reported as flutter.
    from wingtunnel.model.wing import WingModel

    r = find_instabilities(WingModel({"model": "plate", "fiber_deg": 30.0, "sweep_deg": -30.0}),
                           max_speed_m_s=150.0, keep_sweep=False)
    assert r.first_instability == "divergence"
    assert r.flutter_frequency_hz is None or r.flutter_frequency_hz > 5.0


@pytest.mark.parametrize("n_speeds,max_speed", [(3, 90.0), (5, 100.0), (10, 100.0), (400, 100.0)])
def test_a_grid_whose_first_speed_is_past_both_instabilities_still_finds_them(n_speeds: int,
                                                                             max_speed: float) -> None:
    # closed form: divergence at sqrt(k_div) = 10, flutter at c0/k = 20. A grid starting at 30 or 20 took its
    # (unstable) first row as the reference for det(A)'s sign and lost the divergence
    r = find_instabilities(Toy(k_div=100.0), max_speed_m_s=max_speed, n_speeds=n_speeds)  # type: ignore[arg-type]
    assert r.first_instability == "divergence"
    assert r.divergence_speed_m_s == pytest.approx(10.0, abs=0.011)
    assert r.flutter_speed_m_s == pytest.approx(20.0, abs=0.011)


def test_plate_divergence_on_coarse_and_long_grids_is_the_static_one() -> None:
    from wingtunnel.model.registry import load_model

    plate = load_model("plate-3x12")
    static = plate.divergence_speed_m_s()  # det(K - q A0) = 0, no sweep
    for n, vmax in ((10, 150.0), (12, 150.0), (400, 5000.0)):
        r = find_instabilities(plate, max_speed_m_s=vmax, n_speeds=n, keep_sweep=False)
        assert r.first_instability == "divergence", (n, vmax)
        assert r.divergence_speed_m_s == pytest.approx(static, abs=0.011), (n, vmax)


def test_coarse_long_grid_flutter_matches_pk_with_the_same_one_pole() -> None:
    # 10 speeds to 1000 m/s bracket the wing's flutter by 50 and 100 m/s, where mode 1's frequency leaves the
    # bisection's window on the way (it found 68.6 m/s for 54.2); the p-k with the state space's own one-pole
    # C(k) is the independent number (test_registry checks it on the default grid; the rectangular wing of
    # ch. 5, whose strips share one lag)
    from wingtunnel.model.registry import load_model
    from wingtunnel.model.theodorsen import ONE_POLE_WING, exact_pk, one_pole

    wing = load_model("wing-ch5")
    r = find_instabilities(wing, max_speed_m_s=1000.0, n_speeds=10, keep_sweep=False)
    pk = exact_pk(wing, max_speed=120.0, theodorsen_fn=lambda k: one_pole(k, *ONE_POLE_WING))
    assert pk is not None and pk.flutter_speed is not None
    assert r.first_instability == "flutter"
    assert r.flutter_speed_m_s == pytest.approx(pk.flutter_speed, abs=0.05)


def test_pk_sweep_whose_first_speed_is_past_flutter_still_finds_it() -> None:
    # 40 speeds to 3000 m/s start at 75 m/s, above the exact-Theodorsen flutter (55.6 m/s): it was not seen,
    # and a later crossing (170 m/s, 29 Hz) was reported. Likewise the plate to 1500 m/s (84.6 for 32.0)
    from wingtunnel.model.registry import load_model
    from wingtunnel.model.theodorsen import exact_pk

    for name, vmax in (("wing-baseline", 3000.0), ("plate-3x12", 1500.0)):
        model = load_model(name)
        ref, far = exact_pk(model, max_speed=150.0), exact_pk(model, max_speed=vmax)
        assert ref is not None and far is not None and ref.flutter_speed is not None
        assert not ref.unstable_at_first_speed and not far.unstable_at_first_speed
        assert far.flutter_speed == pytest.approx(ref.flutter_speed, abs=0.02), name
        assert far.flutter_frequency == pytest.approx(ref.flutter_frequency, rel=1e-3), name
