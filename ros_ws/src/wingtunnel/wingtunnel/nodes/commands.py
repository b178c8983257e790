"""What a ``/wing/command`` (sensor_msgs/JointState) sets: one rule for the plant, which applies it, and the
stopper, whose controller watchdog is fed only by commands the plant would apply.

A command sets the model inputs it names (``name[i]`` -> ``position[i]``) whose value is finite; names the
model does not have are ignored. A command that sets no input is rejected. Before the stopper used this
rule, any ``/wing/command`` fed its watchdog: an outsider's (joint ``a``, rejected by the plant) kept a
controller that had stopped from timing out.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["command_values", "input_index"]


def input_index(model: str, overrides: Mapping[str, Any] | None = None) -> dict[str, int]:
    """Model input name -> its index in the model's input vector (the joints a command may set)."""
    from wingtunnel.nodes.models import load_node_model

    names = load_node_model(model, overrides).state_space(0.0).input_names  # the same at every airspeed
    return {n: i for i, n in enumerate(names)}


def command_values(msg: Any, index: Mapping[str, int], out: NDArray[np.float64] | None = None) -> bool:
    """Whether the command ``msg`` sets at least one input of ``index`` to a finite value; those values are
    written into ``out`` at their index where given (the other entries are left as they are)."""
    ok = False
    isfinite = math.isfinite
    for name, value in zip(msg.name, msg.position, strict=False):
        i = index.get(name)
        if i is not None and isfinite(value):
            if out is not None:
                out[i] = value
            ok = True
    return ok
