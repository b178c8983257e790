"""Numbers of a session for the report header and ``wingtunnel report --json``."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from wingtunnel.report.data import SessionData

__all__ = ["session_summary"]


def _finite_max_abs(values: np.ndarray) -> float | None:
    v = values[np.isfinite(values)]
    return float(np.abs(v).max()) if v.size else None


def _rms(values: np.ndarray) -> float | None:
    v = values[np.isfinite(values)]
    return float(np.sqrt(np.mean(v * v))) if v.size else None


def _loop_max(data: SessionData, key: str) -> float | None:
    best: float | None = None
    for loop in data.loops.values():
        v = loop.values_us.get(key)
        if v is not None and np.isfinite(v).any():
            m = float(np.nanmax(v))
            best = m if best is None else max(best, m)
    return best


def session_summary(data: SessionData) -> dict[str, Any]:
    """Flat JSON-ready summary: duration, airspeed range, peak/RMS displacement, saturation, deploy, loops.

    The laser RMS is over the session's statistics window (``rms_window`` says which), so that it is the
    session summary's measured laser RMS; the peaks are the whole bag's.
    """
    out: dict[str, Any] = {
        "bag": str(data.bag),
        "duration_s": data.duration_s,
        "messages": int(sum(data.topic_counts.values())),
        "sensors": data.sensors,
    }
    a = data.airspeed_m_s.values
    out["airspeed_min_m_s"] = float(a.min()) if a.size else None
    out["airspeed_max_m_s"] = float(a.max()) if a.size else None
    out["airspeed_final_m_s"] = float(a[-1]) if a.size else None
    out["rms_window"] = data.statistics_window_label()
    for s in data.sensors:
        disp = data.laser_displacement_m[s].values
        out[f"max_abs_displacement_{s}_m"] = _finite_max_abs(disp)  # the whole bag's
        win = data.in_statistics_window(s)
        out[f"rms_displacement_{s}_m"] = _rms(disp if win is None else disp[win])
    for name, ser in data.commands.items():
        lim = data.flap_limit_rad if name == "flap" else data.piezo_limit_v
        unit = "rad" if name == "flap" else "v"
        out[f"max_abs_command_{name}_{unit}"] = _finite_max_abs(ser.values)
        v = ser.values[np.isfinite(ser.values)]
        out[f"saturated_fraction_{name}"] = float(np.mean(np.abs(v) >= lim * (1 - 1e-9))) if v.size else None
    out["piezo_limit_v"] = data.piezo_limit_v
    out["flap_limit_rad"] = data.flap_limit_rad
    out["actuator_limits_from"] = data.limits_source
    out["stopper_deployed"] = data.deploy is not None
    out["stopper_deploy_t_s"] = data.deploy.t_s if data.deploy else None
    out["stopper_cause"] = (data.deploy.cause or None) if data.deploy else None
    out["stopper_cause_sensor"] = (data.deploy.sensor or None) if data.deploy else None
    out["jitter_p99_max_us"] = _loop_max(data, "jitter_p99_us")
    out["jitter_max_us"] = _loop_max(data, "jitter_max_us")
    out["controller_latency_p99_max_us"] = _loop_max(data, "latency_p99_us")
    lat = data.command_latency_s.values
    out["command_latency_max_us"] = float(lat.max() * 1e6) if lat.size else None
    from wingtunnel.report.figure import tip_response_peaks_hz

    out["tip_psd_peaks_hz"], out["tip_psd_resolution_hz"] = tip_response_peaks_hz(data)
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in out.items()}
