"""The session's ``suppression`` block: measured RMS beside the predicted open and closed loop (issue 14).

Measured by the plant node (:mod:`wingtunnel.sim.statistics`) over its statistics window, from
``plant_sim.statistics_start_s`` (which :func:`wingtunnel.config.session.node_parameters` derives from
``suppression.settle_s``) to the end: every laser as published, the tip-displacement figure (every plant step,
over the plant's own tip lasers: ``tip_names`` of its window, the published lasers named ``tip*``), the modal
amplitudes at the ``/wing/true_state`` instants, and the fraction of plant steps with an actuator at its limit
or rate limit. Predicted (:mod:`wingtunnel.control.suppression`): the same quantities from the sampled-data
loop at the session's airspeed, with the session's gust, lasers, the plant's tip lasers, plant step and the
gain schedule the controller ran (interpolated at that airspeed, stopper stowed). Reductions in dB are against
the *predicted* open loop, so one session shows what it achieved. ``tolerance_db`` is the 3-sigma statistical
scatter of the measured RMS for this record length (:func:`~wingtunnel.control.suppression.rms_tolerance_db`),
over the same tip lasers. Where the prediction does not apply (the airspeed moved in the window, the stopper
moved, a gust other than white, an open loop with no steady state above flutter) the predicted values are null
and ``notes`` says why; a session that publishes no tip laser has no tip figure (null, with a note), and a
tolerance that cannot be computed is null with a note. A laser's RMS is of its finite readings: each laser
entry counts them (``samples``) beside the ``out_of_range`` (+/-inf) and ``faulted`` (nan) ones it leaves out
(``readings`` in all), and a note says when it left any out or had none.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from wingtunnel.control.suppression import (
    Sampling,
    plant_state_space,
    predicted_pair,
    reduction_db,
    rms_tolerance_db,
)
from wingtunnel.errors import DesignError

__all__ = ["sampling_from_params", "suppression_block"]


def sampling_from_params(plant: dict[str, Any]) -> Sampling:
    """How the plant with these (validated) parameters samples and disturbs the loop."""
    from wingtunnel.sim.sensors import LaserSpec

    g = plant["gust"]
    lasers = {d["name"]: LaserSpec(**d) for d in plant["lasers"]}
    default = LaserSpec("default")
    noise = {n: s.noise_std_m for n, s in lasers.items()}
    res = {n: s.resolution_m for n, s in lasers.items()}
    return Sampling(
        gust_rms_rad=float(g["rms_rad"]),
        gust_bandwidth_hz=float(g["bandwidth_hz"]),
        plant_dt_s=plant["dt_ns"] * 1e-9,
        sensor_period_s=plant["sensor_period_ns"] * 1e-9,
        laser_noise_m=noise or default.noise_std_m,
        laser_resolution_m=res or default.resolution_m,
    )


def _triple(measured: float | None, pair: dict[str, Any], key: str) -> dict[str, float | None]:
    def get(loop: str) -> float | None:
        p = pair.get(loop)
        return None if p is None else p.get(key)

    return {
        "measured": measured,
        "predicted_open_loop": get("open_loop"),
        "predicted_closed_loop": get("closed_loop"),
    }


def _reading_counts(win: dict[str, Any], laser: str) -> dict[str, int | None]:
    """The window's readings of ``laser``: ``samples`` (finite: the measured RMS is of these),
    ``out_of_range`` (+/-inf), ``faulted`` (nan) and ``readings`` (all three); None where the plant did not
    count them."""
    counts = {
        "samples": (win.get("laser_samples") or {}).get(laser),
        "out_of_range": (win.get("laser_out_of_range") or {}).get(laser),
        "faulted": (win.get("laser_faulted") or {}).get(laser),
    }
    known = [c for c in counts.values() if c is not None]
    return {**counts, "readings": sum(known) if len(known) == len(counts) else None}


def _readings_note(laser: str, e: dict[str, Any]) -> str | None:
    """Why a laser's measured RMS leaves readings out, or is missing (None: every reading counted)."""
    total, good, out, bad = e["readings"], e["samples"], e["out_of_range"], e["faulted"]
    if total is None:
        return None if e["measured"] is not None else f"{laser}: the plant did not count its readings"
    if total == 0:
        return f"{laser}: no reading in the window: no measured RMS"
    if good == total:
        return None
    if out and bad:
        what = f"{out} out of range and {bad} faulted (nan) of {total} readings"
    else:
        what = f"{out or bad} of {total} readings " + ("out of range" if out else "faulted (nan)")
    if not good:
        return f"{laser}: no {'valid' if bad else 'in-range'} reading ({what}): no measured RMS"
    if bad:
        return f"{laser}: {what}: its RMS is of the {good} valid ones" + (", an underestimate" if out else "")
    return f"{laser}: {what}: its RMS is of the {good} in-range ones, an underestimate"


def suppression_block(
    cfg: dict[str, Any], params: dict[str, dict[str, Any]], plant: dict[str, Any], schedule_path: Path | None
) -> dict[str, Any] | None:
    """The block (None when the plant reported no window: e.g. a plant that did not start)."""
    win = plant.get("window")
    if not win or not win.get("steps"):
        return None
    from wingtunnel.config.schema import validate
    from wingtunnel.nodes import controller as controller_node
    from wingtunnel.nodes import plant_sim as plant_node

    params = {
        "plant_sim": validate(params["plant_sim"], plant_node.PARAMETERS, "plant_sim"),
        "controller": validate(params["controller"], controller_node.PARAMETERS, "controller"),
    }
    notes: list[str] = []
    ctl = params["controller"]
    closed = ctl["mode"] != "off"
    v_lo, v_hi = win.get("airspeed_min_m_s"), win.get("airspeed_max_m_s")
    airspeed = None if v_lo is None or v_hi is None else 0.5 * (v_lo + v_hi)
    usable = True
    if airspeed is None:
        notes.append("no airspeed sample in the window")
        usable = False
    elif v_hi - v_lo > 0.01:
        notes.append(
            f"the airspeed moved in the window ({v_lo:g}...{v_hi:g} m/s): the prediction is for one airspeed"
        )
        usable = False
    p_hi = win.get("stopper_position_max") or 0.0
    if p_hi > 0.0:
        p_lo = win.get("stopper_position_min")
        if p_lo is not None and p_lo >= 1.0:  # deployed before the window opened (e.g. at 0.1 s, open loop)
            notes.append("the stopper was deployed throughout the window: the prediction is for the stowed "
                         "stopper")
        else:
            notes.append("the stopper moved in the window: the prediction is for the stowed stopper")
        usable = False
    if params["plant_sim"]["gust"]["type"] != "white":
        notes.append(
            f"gust {params['plant_sim']['gust']['type']!r}: the prediction covers the white gust only"
        )
        usable = False
    design = None
    if closed and usable:
        if schedule_path is None or not schedule_path.is_file():
            notes.append("the controller's gain schedule is not available (compensator other than lqg?)")
            usable = False
        else:
            from wingtunnel.control.schedule import load_schedule

            assert airspeed is not None
            design = load_schedule(schedule_path).design_at(airspeed, 0.0)
    # the tip figure is the plant's: over the lasers it summed (its tip_names); none published, no tip figure
    tips = list(win.get("tip_names") or [])
    if not tips:
        notes.append(win.get("tip_note") or "no tip figure: the plant reported no tip lasers")
    has_mode1 = "perf_mode1" in (win.get("output_rms") or {})
    if not has_mode1:
        notes.append("no mode-1 figure: the model has no perf_mode1 output")
    pair: dict[str, Any] = {}
    tol: dict[str, float | None] = {"tip": None, "mode1": None}
    if usable:
        from wingtunnel.nodes.models import load_node_model

        assert airspeed is not None
        model = load_node_model(params["plant_sim"]["model"], params["plant_sim"]["model_overrides"])
        sampling = sampling_from_params(params["plant_sim"])
        step = float(params["plant_sim"]["airspeed_step_m_s"])
        pair = predicted_pair(
            model, airspeed, sampling, design, airspeed_step_m_s=step, tip_sensors=tips or None
        )
        for k in ("open_loop_error", "closed_loop_error"):
            if k in pair:
                notes.append(pair[k])
        span = win.get("span_s") or 0.0
        if span > 0:
            ss = plant_state_space(model, airspeed, step)
            failed: dict[str, list[str]] = {}
            mode1_out = ["perf_mode1"] if has_mode1 else []
            for key, outputs in (("tip", [f"laser_{n}" for n in tips]), ("mode1", mode1_out)):
                if not outputs:
                    continue  # no such figure: said above
                try:
                    tol[key] = rms_tolerance_db(ss, sampling, design, outputs, span)
                except DesignError as exc:
                    failed.setdefault(str(exc), []).append(key)
            notes.extend(f"tolerance_db ({', '.join(k)}): not computed: {m}" for m, k in failed.items())
        else:
            notes.append("tolerance_db: not computed: the window spans no time")
    mode1 = (win.get("output_rms") or {}).get("perf_mode1")
    tip = win.get("tip_rms_m")
    p_open = pair.get("open_loop") or {}
    tip_pair = pair if tips else {}  # no tip laser measured: no tip figure predicted either
    out: dict[str, Any] = {
        "window_s": [
            win.get("start_s"),
            None if win.get("span_s") is None else win["start_s"] + win["span_s"],
        ],
        "airspeed_m_s": airspeed,
        "controller": "on" if closed else "off",
        "tip_rms_m": _triple(tip, tip_pair, "tip_rms_m"),
        "mode1_rms": _triple(mode1, pair, "mode1_rms"),
        "laser_rms_m": {
            n: {
                "measured": m,
                "predicted_open_loop": ((pair.get("open_loop") or {}).get("laser_rms_m") or {}).get(n),
                "predicted_closed_loop": ((pair.get("closed_loop") or {}).get("laser_rms_m") or {}).get(n),
                **_reading_counts(win, n),
            }
            for n, m in (win.get("laser_rms_m") or {}).items()
        },
        "tip_reduction_db": {
            "measured": reduction_db(p_open.get("tip_rms_m"), tip) if tips else None,
            "predicted": tip_pair.get("tip_reduction_db"),
        },
        "mode1_reduction_db": {
            "measured": reduction_db(p_open.get("mode1_rms"), mode1),
            "predicted": pair.get("mode1_reduction_db"),
        },
        "tolerance_db": tol,
        "saturated_fraction": win.get("limited_fraction"),
        "command_rms_predicted": (pair.get("closed_loop") or {}).get("command_rms"),
        "notes": notes,
    }
    out["notes"].extend(filter(None, (_readings_note(n, e) for n, e in out["laser_rms_m"].items())))
    sat = out["saturated_fraction"]
    if sat is not None and sat > 0.01:
        out["notes"].append(
            f"actuators at their limit or rate limit in {100 * sat:.1f} % of the plant steps: "
            "the loop is not linear, measured and predicted may differ"
        )
    if not math.isfinite(float(tip or 0.0)):
        out["notes"].append("tip RMS is not finite")
    return out
