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

from collections.abc import Sequence
from typing import Any

from wingtunnel.nodes.models import load_node_model

__all__ = ["LqgSchedule", "lqg_schedule"]


def _grid(params: dict[str, Any]) -> list[float]:
    if params["schedule_airspeeds_m_s"]:
        return sorted(float(v) for v in params["schedule_airspeeds_m_s"])
    v0 = float(params["initial_airspeed_m_s"])
    lo = max(2.5, v0 - 10.0)  # the LQG design needs airspeed > 0
    return [lo + 2.5 * i for i in range(round((v0 + 10.0 - lo) / 2.5) + 1)]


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

    def update(self, comp: Any, airspeed_m_s: float, stopper_position: float) -> None:
        self.schedule.interpolate_into(comp, airspeed_m_s, stopper_position)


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
