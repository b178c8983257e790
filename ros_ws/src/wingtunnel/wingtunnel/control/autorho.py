"""``rho auto``: the design chooses its own control weight (issue 14).

Criterion (one design point, one stopper configuration): the **smallest** rho — the most authority — of the
half-decade grid :data:`RHO_CANDIDATES` (1e-2 ... 1e-10) for which

* the design exists and its closed loop at the design point is stable, and
* the predicted commands stay within the limits with saturation rare: ``margin`` (3) times the predicted RMS
  command is at most the command limit, and ``margin`` times the predicted RMS command *rate*
  (``(u_k - u_{k-1}) / T``) at most the rate limit, for every actuator. The prediction is the sampled-data
  loop as the simulator runs it (:mod:`wingtunnel.control.suppression`: held gust, laser noise, plant step),
  with the design's gust RMS. For a Gaussian command, 3 sigma within the limit means the limit is reached in
  about 0.3 % of the samples.

Every candidate is evaluated (only the regulator is recomputed per candidate,
:func:`~wingtunnel.control.design.with_rho`: the Kalman filter does not depend on rho). Commands do not always
grow as rho falls: above the open-loop flutter speed the loop needs authority just to stay stable, and a
weak (high-rho) design lets the flutter mode ring, so its commands are large too. Where **no** candidate
meets the criterion (wing-baseline with the two piezo banks above ~55 m/s: even the least-command design
needs ~88 V RMS at 57 m/s, a 2.3 sigma margin), the choice is the most authority whose worst command-to-limit
ratio is within 5 % of the least any candidate achieves, and ``criterion_met`` is false with the margin it
has (``sigma_margin``): saturation is then not rare, and the session says how often it happened.

A gain schedule applies the criterion at every grid point and stopper configuration separately (so the
schedule has the most authority the limits allow at each airspeed), then checks that the interpolated
compensator keeps the loop stable between grid points, stowed and deployed
(:func:`check_schedule_stability`; the blend during the stopper's 0.1 s travel is reported, not required to
be stable: :func:`travel_spectral_radii`).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

from wingtunnel.control.design import DesignParameters, LQGDesign, design_lqg, with_rho
from wingtunnel.control.suppression import Sampling, loop_statistics
from wingtunnel.control.weights import gust_rms_rad
from wingtunnel.errors import DesignError

__all__ = [
    "RHO_CANDIDATES",
    "RhoChoice",
    "check_schedule_stability",
    "choose_rho",
    "criterion_text",
    "travel_spectral_radii",
]

#: Candidate control weights, largest (least authority) first: 1e-2, 3.16e-3, ..., 1e-10.
RHO_CANDIDATES: tuple[float, ...] = tuple(10.0 ** (-k / 2) for k in range(4, 21))

#: Commands and command rates: this many predicted RMS within the limits.
SIGMA_MARGIN = 3.0


def criterion_text(margin: float = SIGMA_MARGIN) -> str:
    return (
        f"smallest rho of 1e-2...1e-10 (half decades) with {margin:g} x predicted RMS command <= limit and "
        f"{margin:g} x predicted RMS command rate <= rate limit, closed loop stable"
    )


@dataclass(frozen=True)
class RhoChoice:
    """The chosen rho at one point and why the next smaller one was not taken."""

    rho: float
    airspeed_m_s: float
    stopper_position: float
    command_rms: dict[str, float]
    command_rate_rms_per_s: dict[str, float]
    binding: str  # what limits more authority: "<actuator> limit" / "<actuator> rate" / "grid end"
    criterion_met: bool = True
    sigma_margin: float = math.inf  # limit / predicted RMS of the binding command (>= margin when met)

    def as_dict(self) -> dict[str, Any]:
        return {
            "rho": self.rho,
            "airspeed_m_s": self.airspeed_m_s,
            "stopper_position": self.stopper_position,
            "command_rms": self.command_rms,
            "command_rate_rms_per_s": self.command_rate_rms_per_s,
            "binding": self.binding,
            "criterion_met": self.criterion_met,
            "sigma_margin": None if math.isinf(self.sigma_margin) else self.sigma_margin,
        }


def _ratio(design: LQGDesign, cmd: dict[str, float], rate: dict[str, float]) -> tuple[float, str]:
    """Largest predicted RMS / limit over the commands and command rates, and which one it is."""
    worst, what = 0.0, ""
    for a, lim, rl in zip(design.actuators, design.u_limit, design.rate_limit_per_s, strict=True):
        for r, w in (
            (cmd[a] / lim, f"{a} limit"),
            ((rate[a] / rl) if math.isfinite(rl) else 0.0, f"{a} rate"),
        ):
            if r > worst:
                worst, what = r, w
    return worst, what


def choose_rho(
    model: Any,
    airspeed_m_s: float,
    params: DesignParameters,
    *,
    stopper_position: float = 0.0,
    sampling: Sampling | None = None,
    candidates: Sequence[float] = RHO_CANDIDATES,
    margin: float = SIGMA_MARGIN,
) -> tuple[LQGDesign, RhoChoice]:
    """The design with the automatically chosen rho at one condition (see module docstring).

    Raises
    ------
    DesignError
        No candidate gives a design (one line).
    """
    ss = model.state_space(airspeed_m_s, stopper_position=stopper_position)
    if sampling is None:
        sampling = Sampling(gust_rms_rad=gust_rms_rad(ss, params.gust_rms_rad))
    rows: list[tuple[float, LQGDesign, Any, float, str]] = []
    design: LQGDesign | None = None
    if getattr(model, "speed_unit", "") == "nondim":
        raise DesignError("rho auto: the criterion is for the simulated wing (seconds); give rho for a model "
                          "on "
                          "non-dimensional time")
    for rho in candidates:
        if design is None:  # a bad actuator, sensor or parameter is the user's error: raised, not skipped
            design = design_lqg(model, airspeed_m_s, replace(params, rho=rho),
                                stopper_position=stopper_position)
        try:
            design = with_rho(design, ss, rho)
            pred = loop_statistics(ss, sampling, design)
        except DesignError:
            continue
        r, what = _ratio(design, pred.command_rms, pred.command_rate_rms_per_s)
        rows.append((rho, design, pred, r, what))
    if not rows:
        raise DesignError(f"rho auto: no design found at {airspeed_m_s:g} m/s for any rho of 1e-2...1e-10")
    ok = [row for row in rows if margin * row[3] <= 1.0]
    if ok:
        pick = min(ok, key=lambda row: row[0])
        after = [row for row in rows if row[0] < pick[0]]
        binding = after[0][4] if after else "grid end"
        met = True
    else:  # above flutter the loop needs authority just to stay stable: the least saturation any rho gives
        least = min(row[3] for row in rows)
        pick = min((row for row in rows if row[3] <= 1.05 * least), key=lambda row: row[0])
        binding, met = pick[4], False
    rho, d, pred, r, _ = pick
    return d, RhoChoice(
        rho=rho,
        airspeed_m_s=float(airspeed_m_s),
        stopper_position=float(stopper_position),
        command_rms=pred.command_rms,
        command_rate_rms_per_s=pred.command_rate_rms_per_s,
        binding=binding,
        criterion_met=met,
        sigma_margin=float(1.0 / r) if r > 0 else math.inf,
    )


def check_schedule_stability(
    model: Any, schedule: Any, *, stopper_positions: Sequence[float] = (0.0, 1.0)
) -> float:
    """Largest closed-loop spectral radius of the interpolated schedule over its grid points and the midpoints
    between them, at each of ``stopper_positions``; a DesignError names the first unstable condition."""
    worst = 0.0
    for p in stopper_positions:
        for v, rad in travel_spectral_radii(model, schedule, p):
            if not rad < 1.0:
                raise DesignError(
                    f"schedule: interpolated compensator not stable at {v:g} m/s, stopper {p:g} "
                    f"(spectral radius {rad:.6f})"
                )
            worst = max(worst, rad)
    return float(worst)


def travel_spectral_radii(model: Any, schedule: Any, stopper_position: float) -> list[tuple[float, float]]:
    """(airspeed, closed-loop spectral radius) of the interpolated schedule at the grid points and midpoints.

    Between stowed (0) and deployed (1) the compensator is a blend of the two designs; during the 0.1 s
    travel the blend need not be stable (a fixed rho schedule of wing-baseline has radius 1.013 at 64.5 m/s,
    stopper 0.25). The session figures report it, the schedule check does not refuse it.
    """
    from wingtunnel.control.performance import closed_loop_spectral_radius

    grid = [float(v) for v in schedule.airspeeds_m_s]
    speeds = sorted(set(grid) | {0.5 * (a + b) for a, b in itertools.pairwise(grid)})
    p = float(stopper_position)
    return [
        (v, closed_loop_spectral_radius(model.state_space(v, stopper_position=p), schedule.design_at(v, p)))
        for v in speeds
    ]
