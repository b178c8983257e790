"""Predicted open- and closed-loop PSD of the tip lasers, for the report's PSD panel (issue 14).

From the bag alone: the plant and controller parameters the session recorded (``wingtunnel_node_parameters``)
and the gain schedule the controller ran, which a session copies into its bag directory
(:data:`SCHEDULE_FILE`). The prediction is :func:`wingtunnel.control.suppression.output_psd` at the session's
constant airspeed, stopper stowed, white gust; any other session, or one whose model cannot be loaded (a model
file moved since the session), gets no overlay (and says why).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from wingtunnel.errors import ConfigError, DesignError

__all__ = ["SCHEDULE_FILE", "predicted_tip_psds"]

#: The controller's gain schedule, next to the bag's metadata.yaml.
SCHEDULE_FILE = "controller_schedule.npz"


def predicted_tip_psds(data: Any, sensors: list[str], f_hz: np.ndarray
                       ) -> tuple[dict[str, dict[str, np.ndarray | None]], str | None]:
    """``{sensor: {"open_loop": psd | None, "closed_loop": psd | None}}`` [m^2/Hz] on ``f_hz`` and a reason
    when there is nothing to draw."""
    from wingtunnel.config.schema import validate
    from wingtunnel.control.schedule import load_schedule
    from wingtunnel.control.suppression import output_psd, plant_state_space
    from wingtunnel.nodes import controller as controller_node
    from wingtunnel.nodes import plant_sim as plant_node
    from wingtunnel.nodes.models import load_node_model
    from wingtunnel.nodes.session_suppression import sampling_from_params

    raw = data.node_parameters
    if "plant_sim" not in raw:
        return {}, "no plant parameters in the bag"
    try:
        plant = validate(raw["plant_sim"], plant_node.PARAMETERS, "plant_sim")
        ctl = validate(raw.get("controller", {"mode": "off"}), controller_node.PARAMETERS, "controller")
    except ConfigError as exc:
        return {}, str(exc)
    a = plant["airspeed"]
    if a["kind"] != "constant" or plant["gust"]["type"] != "white":
        return {}, "prediction only for a constant airspeed and the white gust"
    v = float(a["airspeed_m_s"])
    design = None
    if ctl["mode"] != "off":
        bag = Path(data.bag)
        f = (bag if bag.is_dir() else bag.parent) / SCHEDULE_FILE
        if not f.is_file():
            return {}, f"no {SCHEDULE_FILE} in the bag directory"
        design = load_schedule(f).design_at(v, 0.0)
    try:
        model = load_node_model(plant["model"], plant["model_overrides"])
    except ConfigError as exc:  # e.g. the model's YAML file has moved since the session (as report.modes)
        return {}, f"model could not be loaded ({exc})"
    ss = plant_state_space(model, v, float(plant["airspeed_step_m_s"]))
    sampling = sampling_from_params(plant)
    out: dict[str, dict[str, np.ndarray | None]] = {}
    for s in sensors:
        row: dict[str, np.ndarray | None] = {}
        for key, d in (("open_loop", None), ("closed_loop", design)):
            if key == "closed_loop" and design is None:
                row[key] = None
                continue
            try:
                row[key] = output_psd(ss, sampling, d, f"laser_{s}", f_hz.tolist())
            except DesignError:   # e.g. the open loop above flutter has no steady state
                row[key] = None
        out[s] = row
    return out, None
