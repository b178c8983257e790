"""Load the aeroelastic model a node runs on.

``model`` is a built-in name or YAML path handed to :func:`wingtunnel.model.registry.load_model`, or a
``module:function`` reference (for tests and plug-ins: the function takes the overrides mapping and returns
an :class:`~wingtunnel.model.base.AeroelasticModel`).
"""

from __future__ import annotations

import importlib
import json
from collections.abc import Mapping, Sequence
from typing import Any

from wingtunnel.errors import ConfigError
from wingtunnel.model.base import AeroelasticModel

__all__ = ["check_monitored", "laser_names", "load_node_model", "published_lasers", "waking_sensor"]


_CACHE: dict[str, AeroelasticModel] = {}


def load_node_model(model: str, overrides: Mapping[str, Any] | None = None) -> AeroelasticModel:
    """The model named by ``model`` with ``overrides`` (one instance per process and configuration)."""
    key = json.dumps([model, dict(overrides or {})], sort_keys=True, default=str)
    hit = _CACHE.get(key)
    if hit is None:
        hit = _CACHE[key] = _load(model, overrides)
    return hit


def _load(model: str, overrides: Mapping[str, Any] | None) -> AeroelasticModel:
    overrides = dict(overrides or {})
    if ":" in model and not model.endswith((".yaml", ".yml")) and "/" not in model.split(":", 1)[0]:
        modname, func = model.split(":", 1)
        try:
            factory = getattr(importlib.import_module(modname), func)
        except (ImportError, AttributeError) as exc:
            raise ConfigError(f"model: cannot import {model!r} ({exc})") from None
        return factory(overrides)
    try:
        from wingtunnel.model.registry import load_model
    except ImportError:
        raise ConfigError(
            f"model: {model!r} needs wingtunnel.model.registry, which is not available"
        ) from None
    return load_model(model, overrides)


def laser_names(model: str, overrides: Mapping[str, Any] | None = None) -> list[str]:
    """Laser sensor names of a model: its configuration's ``sensors`` list (no build), else its outputs."""
    if ":" not in model:
        try:
            from wingtunnel.model.registry import load_config

            data, _ = load_config(model, dict(overrides or {}))
            listed = data.get("sensors")
            if (
                isinstance(listed, list)
                and listed
                and all(isinstance(d, dict) and "name" in d for d in listed)
            ):
                return [str(d["name"]) for d in listed]
        except (ImportError, ConfigError):
            pass
    names = [
        n[len("laser_") :]
        for n in load_node_model(model, overrides).state_space(0.0).output_names
        if n.startswith("laser_")
    ]
    if not names:
        raise ConfigError(f"model: {model!r} has no laser_* outputs")
    return names


def waking_sensor(used: Sequence[str], published: Sequence[str]) -> str | None:
    """The sensor of ``used`` whose laser sample arrives last in each sample set, or ``None``.

    The plant publishes one sample's lasers back to back in ``published`` order (:func:`published_lasers`);
    from one participant to another DDS delivers them in that order. A node that acts on a complete set
    (the controller's sample trigger, the stopper's supervisor step) needs to wake only for this one: the
    others are subscribed with ``wake=False`` and dispatched just before it, in the same wake-up. Should the
    order differ, a set is completed by the node's next wake-up instead (its deadline or watchdog tick, or
    the next sample), never lost. ``None`` (wake on every sensor) when a used sensor is not in
    ``published`` or ``used`` has fewer than two.
    """
    if len(used) < 2 or any(u not in published for u in used):
        return None
    return max(used, key=list(published).index)


def check_monitored(monitored: Sequence[str], published: Sequence[str], where: str) -> None:
    """Refuse monitored sensors the plant does not publish (``published`` empty: not known, not checked).

    A stopper watching a laser that never delivers is never stepped: no trigger of any kind would fire.

    Raises
    ------
    ConfigError
        One line naming the first unknown sensor and the plant's lasers.
    """
    for name in monitored:
        if published and name not in published:
            known = ", ".join(published)
            raise ConfigError(f"{where}: unknown sensor {name!r}; the plant publishes {known}")


def published_lasers(params: Mapping[str, Any]) -> list[str]:
    """The plant's lasers in publishing order, as a node sees them: its ``sensors`` parameter (a session
    hands every node the plant's list), else the model's lasers; ``[]`` for a model that has none."""
    listed = list(params.get("sensors") or [])
    if listed:
        return listed
    try:
        return laser_names(params["model"], params.get("model_overrides"))
    except ConfigError:
        return []
