"""The controller's LQG gain schedule from the control-design package (:mod:`wingtunnel.control`).

Either a schedule file made by ``wingtunnel design`` (``schedule_file``; refused if it was made for another
model configuration, rate, actuator or sensor set), or a schedule designed when the node starts: the model's
LQG (:func:`wingtunnel.control.design.design_lqg`) on an airspeed grid (``schedule_airspeeds_m_s``;
sessions pass 2.5 m/s steps covering the airspeed profile with 7.5 m/s margin; alone the node uses 10 m/s
either side of ``initial_airspeed_m_s``), for the stowed and the deployed stopper. The control weight is
``rho`` (default ``auto``: chosen per grid point, :mod:`wingtunnel.control.autorho`). The node's ``mode``
selects the performance weights: ``flutter`` weights both modal performance
outputs equally; ``vibration`` weights only the first (bending) mode.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from wingtunnel.nodes.models import load_node_model

__all__ = ["LOWEST_DESIGN_M_S", "LOW_SPEED_SPACING_M_S", "LqgSchedule", "extend_down", "lqg_schedule"]


#: Lowest design airspeed (the LQG design needs airspeed > 0) and the widest spacing of the points a grid gets
#: below its profile's points (:func:`extend_down`).
LOWEST_DESIGN_M_S = 2.5
LOW_SPEED_SPACING_M_S = 10.0


def extend_down(grid: Sequence[float], to_m_s: float = 0.0) -> list[float]:
    """``grid`` with design points added below it, down to ``to_m_s`` (at least :data:`LOWEST_DESIGN_M_S`),
    at most :data:`LOW_SPEED_SPACING_M_S` apart.

    A speed-down takes the tunnel below a grid made for the profile, and the schedule clamps to its lowest
    point there: the 50 m/s design of the default session, stopper stowed, is unstable on the wing below
    27 m/s (its 21 Hz torsion mode; found in review). With points every <= 10 m/s down to 2.5 m/s the
    interpolated compensator is stable at every airspeed from 1 to 65 m/s, stowed and deployed (checked at
    1 m/s steps; the schedule's own midpoint check,
    :func:`wingtunnel.control.autorho.check_schedule_stability`, refuses 15 m/s spacing there).
    """
    pts = sorted(float(v) for v in grid)
    lo = max(LOWEST_DESIGN_M_S, float(to_m_s))
    if not pts or pts[0] <= lo:
        return pts
    n = math.ceil((pts[0] - lo) / LOW_SPEED_SPACING_M_S - 1e-9)
    step = (pts[0] - lo) / n
    return [lo + step * i for i in range(n)] + pts


def _grid(params: dict[str, Any]) -> list[float]:
    if params["schedule_airspeeds_m_s"]:
        return sorted(float(v) for v in params["schedule_airspeeds_m_s"])
    v0 = float(params["initial_airspeed_m_s"])
    lo = max(LOWEST_DESIGN_M_S, v0 - 10.0)
    return extend_down([lo + 2.5 * i for i in range(round((v0 + 10.0 - lo) / 2.5) + 1)])


class LqgSchedule:
    """Adapter of :class:`wingtunnel.control.schedule.GainSchedule` to the controller node."""

    def __init__(self, schedule: Any) -> None:
        self.schedule = schedule
        self.sensor_names: Sequence[str] = [
            s[len("laser_") :] if s.startswith("laser_") else s for s in schedule.sensors
        ]
        self.actuator_names: Sequence[str] = list(schedule.actuators)
        self._v0 = float(schedule.airspeeds_m_s[0])

    def compensator(self) -> Any:
        return self.schedule.compensator(self._v0, 0.0)

    def update(self, comp: Any, airspeed_m_s: float, stopper_position: float) -> bool:
        """Interpolate into ``comp``; whether the point lies inside the schedule's grid (else clamped)."""
        return bool(self.schedule.interpolate_into(comp, airspeed_m_s, stopper_position))


def lqg_schedule(params: dict[str, Any]) -> LqgSchedule:
    """Build or load the gain schedule described by the controller parameters (and save it where
    ``schedule_save_path`` says)."""
    sched = _schedule(params)
    if params.get("schedule_save_path"):
        from wingtunnel.control.schedule import save_schedule

        save_schedule(sched.schedule, params["schedule_save_path"])
    return sched


def _schedule(params: dict[str, Any]) -> LqgSchedule:
    from wingtunnel.control.design import DesignParameters
    from wingtunnel.control.schedule import build_schedule, load_schedule

    model = load_node_model(params["model"], params["model_overrides"])
    sensors = tuple(f"laser_{s}" for s in params["sensors"]) or None
    if params["schedule_file"]:
        sched = load_schedule(
            params["schedule_file"],
            config_hash=model.config_hash,
            rate_hz=params["rate_hz"],
            actuators=params["actuators"],
            sensors=list(params["sensors"]) or None,
        )
        return LqgSchedule(sched)
    weights = {"perf_mode2": 0.0} if params["mode"] == "vibration" else {}
    auto = str(params["rho"]).strip().lower() == "auto"
    dp = DesignParameters(
        actuators=tuple(params["actuators"]),
        sensors=sensors,
        rate_hz=params["rate_hz"],
        rho=1e-4 if auto else float(params["rho"]),
        gust_rms_rad=params["gust_rms_rad"] or None,
        performance_weights=weights,
    )
    return LqgSchedule(build_schedule(model, _grid(params), dp, rho_auto=auto))
