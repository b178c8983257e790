"""Sec. 5.5 findings on wing-baseline (fiber -15 deg, sweep 30 deg) at its flutter speed.

Thesis: each single actuator's curve has a horizontal asymptote at high control cost while the combination
of all three keeps falling; for every fiber angle at 30 deg sweep the inboard bank performs best.
"""

from __future__ import annotations

import numpy as np
import pytest

from wingtunnel.control.cost import cost_curves
from wingtunnel.control.performance import open_loop_flutter_speed

registry = pytest.importorskip("wingtunnel.model.registry")

RHOS = np.logspace(0, -16, 17)   # perf outputs are in metres: the cheap end lies 8 decades below the thesis's


@pytest.fixture(scope="module")
def curves():
    model = registry.load_model("wing-baseline")
    uf = open_loop_flutter_speed(model, max_airspeed=150.0)
    assert uf is not None
    ss = model.state_space(0.99 * uf)
    return {c.actuators: c for c in cost_curves(ss, rhos=RHOS)}


def test_singles_level_off_inboard_combinations_keep_falling(curves) -> None:
    for acts, c in curves.items():
        assert np.all(np.isfinite(c.state_cost)), acts
        last3 = c.state_cost[-3:]
        drop = float(last3[0] / last3[-1])           # over the last two decades of rho
        if len(acts) == 1:
            assert drop < 1.1, (acts, drop)
        elif "piezo_inboard" in acts:
            assert drop > 10.0, (acts, drop)


def test_inboard_bank_is_the_strongest_single_actuator(curves) -> None:
    inboard = curves[("piezo_inboard",)].state_cost
    for other in (("piezo_outboard",), ("flap",)):
        # lower asymptote, and lower state cost over the whole cheap half of the sweep
        assert inboard[-1] < 0.5 * curves[other].state_cost[-1], other
        assert np.all(inboard[8:] < curves[other].state_cost[8:]), other


FIG_5_12_SETS = (("piezo_inboard",), ("piezo_outboard",), ("flap",),
                 ("piezo_inboard", "piezo_outboard", "flap"))


def _fig_5_12(fiber_deg: float) -> dict[tuple[str, ...], float]:
    """Cheap-end state cost of the fig. 5.12 sets: chapter-5 wing, 30 deg sweep, at 0.99 x flutter speed."""
    from wingtunnel.control.cost import cost_curve
    model = registry.load_model("wing-ch5", {"fiber_deg": fiber_deg, "sweep_deg": 30.0})
    uf = open_loop_flutter_speed(model, max_airspeed=150.0)
    assert uf is not None
    ss = model.state_space(0.99 * uf)
    out = {}
    for a in FIG_5_12_SETS:
        # the cheapest rho whose design passed its checks: at rho 1e-16 the piezo_outboard design fails them
        # on this machine (NaN, as cost_curve documents); the curve has flattened by 1e-12 (within 8 %)
        sc = cost_curve(ss, a, np.logspace(-8, -16, 3)).state_cost
        finite = sc[np.isfinite(sc)]
        assert finite.size >= 2, (a, sc)
        out[a] = float(finite[-1])
    return out


def test_fig_5_12_inboard_strongest_and_bend_twist_benefit() -> None:
    zero, minus15 = _fig_5_12(0.0), _fig_5_12(-15.0)
    for costs in (zero, minus15):
        inboard = costs[("piezo_inboard",)]
        assert inboard < costs[("piezo_outboard",)] and inboard < costs[("flap",)]
    # bend-twist coupling (-15 deg) lets the three actuators go much further than the uncoupled 0 deg wing
    all3 = ("piezo_inboard", "piezo_outboard", "flap")
    assert minus15[all3] < 0.01 * zero[all3]
