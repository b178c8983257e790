"""rho auto (control/autorho.py): the chosen weight satisfies the stated criterion and the next one does not.

Each check recomputes the neighbouring candidate with a full ``design_lqg`` (not the regulator-only shortcut
the search uses), so the shortcut is checked too.
"""

from __future__ import annotations

import pytest

from wingtunnel.control.autorho import RHO_CANDIDATES, SIGMA_MARGIN, choose_rho
from wingtunnel.control.design import DesignParameters, design_lqg
from wingtunnel.control.schedule import build_schedule
from wingtunnel.control.suppression import Sampling, loop_statistics
from wingtunnel.nodes.models import load_node_model

PIEZOS = ("piezo_inboard", "piezo_outboard")


@pytest.fixture(scope="module")
def wing():
    return load_node_model("wing-baseline")


def _worst_ratio(wing, v, rho, acts):
    d = design_lqg(wing, v, DesignParameters(actuators=acts, rho=rho))
    p = loop_statistics(wing.state_space(v), Sampling(), d)
    return max(
        max(p.command_rms[a] / lim, p.command_rate_rms_per_s[a] / rl)
        for a, lim, rl in zip(d.actuators, d.u_limit, d.rate_limit_per_s, strict=True)
    )


@pytest.mark.parametrize("acts", [PIEZOS, ("piezo_inboard", "piezo_outboard", "flap")])
def test_below_flutter_the_smallest_rho_within_3_sigma(wing, acts) -> None:
    d, c = choose_rho(wing, 48.0, DesignParameters(actuators=acts))
    assert c.criterion_met and d.params.rho == c.rho
    assert SIGMA_MARGIN * _worst_ratio(wing, 48.0, c.rho, acts) <= 1.0
    i = RHO_CANDIDATES.index(c.rho)
    assert i + 1 < len(RHO_CANDIDATES)
    assert SIGMA_MARGIN * _worst_ratio(wing, 48.0, RHO_CANDIDATES[i + 1], acts) > 1.0
    assert c.sigma_margin >= SIGMA_MARGIN


def test_above_flutter_no_rho_meets_3_sigma_and_the_least_saturation_is_taken(wing) -> None:
    _, c = choose_rho(wing, 57.0, DesignParameters(actuators=PIEZOS))
    assert not c.criterion_met
    ratios = {r: _worst_ratio(wing, 57.0, r, PIEZOS) for r in RHO_CANDIDATES}
    assert min(ratios.values()) * SIGMA_MARGIN > 1.0  # the criterion really cannot be met
    assert ratios[c.rho] <= 1.05 * min(ratios.values())
    assert all(ratios[r] > 1.05 * min(ratios.values()) for r in RHO_CANDIDATES if r < c.rho)


def test_auto_schedule_records_its_choices_and_is_stable(wing) -> None:
    grid = [45.5, 48.0, 50.5]
    s = build_schedule(wing, grid, DesignParameters(actuators=PIEZOS), rho_auto=True)
    info = s.header["rho_auto"]
    assert set(info["choices"]) == {"stowed", "deployed"}
    assert [c["airspeed_m_s"] for c in info["choices"]["stowed"]] == grid
    assert info["max_spectral_radius"] < 1.0
    # the stowed grid point at 48 m/s is exactly the single-point choice
    d, c = choose_rho(wing, 48.0, DesignParameters(actuators=PIEZOS))
    assert info["choices"]["stowed"][1]["rho"] == c.rho
    assert s.design_at(48.0).K == pytest.approx(d.K)
