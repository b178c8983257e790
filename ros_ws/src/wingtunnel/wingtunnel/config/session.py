"""Session files: one YAML describing a closed-loop wind-tunnel run, and its translation to node parameters.

A session names the model, how long to run, on which backend, the tunnel airspeed profile, the gusts, the
laser sensors, the controller (on/off, actuators, rate), the stopper and where the bag goes. Every key is
checked by :data:`SESSION_SCHEMA`; a bad file or key is a one-line :class:`~wingtunnel.errors.ConfigError`
naming the key (``session.gust.type: expected one of ...``). The built-in default is
``config/builtin/session-default.yaml`` (``wingtunnel session`` with no arguments).

The node parameters (:func:`node_parameters`) are derived from the validated session, so that the defaults
live in one place: the nodes' own schemas in :mod:`wingtunnel.nodes`.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from wingtunnel.config.schema import Field, load_yaml, validate
from wingtunnel.errors import ConfigError
from wingtunnel.nodes import controller as controller_node
from wingtunnel.nodes import plant_sim as plant_node
from wingtunnel.nodes import stopper as stopper_node
from wingtunnel.nodes.lqg_schedule import extend_down
from wingtunnel.nodes.models import check_monitored, laser_names, load_node_model

__all__ = ["BUILTIN_SESSION", "SESSION_SCHEMA", "load_session", "node_parameters", "validate_session"]

BUILTIN_SESSION = Path(__file__).resolve().parent / "builtin" / "session-default.yaml"

_NODES: dict[str, Any] = {"plant_sim": plant_node, "controller": controller_node, "stopper": stopper_node}

#: Session keys that are node parameters: section -> ((session key, node, node parameter), ...). Their field
#: (default, range, doc) is the node's own (:func:`node_field`); :func:`node_parameters` copies the values.
NODE_KEYS: dict[str, tuple[tuple[str, str, str], ...]] = {
    "controller": tuple(
        (k, "controller", k)
        for k in (
            "mode", "actuators", "rate_hz", "rho", "compensator", "schedule_file", "schedule_airspeeds_m_s"
        )
    ),
    "stopper": (
        *((k, "stopper", k) for k in ("logic", "safety", "displacement_limit_m", "persistence_samples")),
        ("monitored_sensors", "stopper", "monitored_sensors"),
        ("travel_time_s", "plant_sim", "stopper_travel_time_s"),
        ("speed_down_target_m_s", "stopper", "speed_down_target_m_s"),
        ("speed_down_rate_m_s2", "plant_sim", "speed_down_rate_m_s2"),
    ),
    "plant": tuple(
        (k, "plant_sim", k)
        for k in (
            "dt_ns",
            "sensor_period_ns",
            "airspeed_step_m_s",
            "stopper_step",
            "piezo_limit_v",
            "piezo_slew_v_s",
            "flap_limit_rad",
            "flap_rate_rad_s",
            "initial_state",
        )
    ),
}


def node_field(node: str, key: str, name: str | None = None, **changes: Any) -> Field:
    """The parameter ``key`` of node ``node`` (its schema field), renamed to ``name`` and with ``changes``."""
    field = next(f for f in _NODES[node].PARAMETERS if f.name == key)
    return dataclasses.replace(field, name=name or key, **changes)


def _section(section: str, **changes: dict[str, Any]) -> tuple[Field, ...]:
    return tuple(node_field(n, k, s, **changes.get(s, {})) for s, n, k in NODE_KEYS[section])


CONTROLLER_FIELDS: tuple[Field, ...] = (
    Field("enabled", bool, True, doc="run the compensator (false: the controller node commands zero)"),
    *_section(
        "controller",
        mode={"choices": tuple(c for c in node_field("controller", "mode").choices or () if c != "off")},
    ),
)

STOPPER_FIELDS: tuple[Field, ...] = (
    Field("enabled", bool, True, doc="run the stopper (safety) node"),
    *_section("stopper"),
)

PLANT_FIELDS: tuple[Field, ...] = _section("plant")

BAG_FIELDS: tuple[Field, ...] = (
    Field("enabled", bool, True, doc="record the session"),
    Field("dir", str, "", doc="bag directory ('' = bags/<YYYYmmdd-HHMMSS>)"),
)

DDS_FIELDS: tuple[Field, ...] = (
    Field("domain_id", int, None, ge=0, le=232, nullable=True, doc="ROS_DOMAIN_ID (null: a free one)"),
    Field("start_timeout_s", float, 30.0, gt=0, le=600, doc="wait for all nodes to come up"),
    Field("realtime_priority", int, 20, ge=0, le=99, doc="SCHED_FIFO priority of the processes (0: off)"),
    *(Field(f"{node}_backend", str, "", choices=("", "dds", "rclpy"),
            doc=f"the {node} process's own backend in a mixed session ('' = the session's backend)")
      for node in ("plant_sim", "controller", "stopper")),
    Field(
        "controller_phase_offset_s",
        float,
        0.0001,
        ge=0,
        le=0.1,
        doc="the controller's phase_offset_s in processes on a wall clock (its ticks fall this long after "
        "nearly every period's laser samples have arrived)",
    ),
)

SECURITY_FIELDS: tuple[Field, ...] = (
    Field("keystore", str, "",
          doc="DDS Security keystore (wingtunnel security create-keystore): every process "
          "of the session runs in its enclave /wingtunnel/<name>, enforced ('' = no security)"),
)

SUPPRESSION_FIELDS: tuple[Field, ...] = (
    Field(
        "settle_s",
        float,
        5.0,
        ge=0,
        le=3600,
        doc="the suppression figures (RMS) are summed from this time on (at most half the session), after "
        "the start-up transient (wing-baseline's slowest lightly damped mode decays in ~1.4 s)",
    ),
)

SESSION_SCHEMA: tuple[Field, ...] = (
    node_field("plant_sim", "model"),
    node_field("plant_sim", "model_overrides"),
    Field("duration_s", float, 15.0, gt=0, le=86_400, doc="simulated/run time"),
    Field(
        "backend",
        str,
        "auto",
        choices=("auto", "dds", "inproc", "rclpy"),
        doc="auto: rclpy where it imports, else dds",
    ),
    Field("seed", int, 1, ge=0, doc="seed of gusts and sensor noise"),
    Field("airspeed", "dict", None, fields=plant_node.AIRSPEED_FIELDS, doc="tunnel airspeed profile"),
    Field(
        "gust",
        "dict",
        None,
        fields=tuple(f for f in plant_node.GUST_FIELDS if f.name != "seed"),
        doc="gust source (seeded by the session seed)",
    ),
    Field(
        "sensors",
        "list",
        [],
        item="dict",
        fields=plant_node.LASER_FIELDS,
        doc="laser sensors (empty: every laser of the model, defaults)",
    ),
    Field("controller", "dict", None, fields=CONTROLLER_FIELDS),
    Field("stopper", "dict", None, fields=STOPPER_FIELDS),
    Field("plant", "dict", None, fields=PLANT_FIELDS),
    Field("bag", "dict", None, fields=BAG_FIELDS),
    Field("dds", "dict", None, fields=DDS_FIELDS),
    Field("security", "dict", None, fields=SECURITY_FIELDS, doc="secure session (docs/security.md)"),
    Field("suppression", "dict", None, fields=SUPPRESSION_FIELDS, doc="measured vs predicted suppression"),
)


#: Sections whose keys depend on a discriminating key: section -> (that key, {key: the values it applies to}).
KIND_KEYS: dict[str, tuple[str, dict[str, tuple[str, ...]]]] = {
    "airspeed": ("kind", plant_node.AIRSPEED_KIND_KEYS),
    "gust": ("type", plant_node.GUST_TYPE_KEYS),
}


#: The fields of the sections in :data:`KIND_KEYS`.
SECTION_FIELDS: dict[str, tuple[Field, ...]] = {
    f.name: f.fields for f in SESSION_SCHEMA if f.name in KIND_KEYS and f.fields is not None
}


def _check_kind_keys(data: Mapping[str, Any], cfg: dict[str, Any]) -> None:
    """Refuse a key given (in the file, before defaults) for another airspeed kind or gust type than the one
    chosen: it would be ignored (a ramp's start_m_s without kind: ramp ran at the constant default). A key at
    its default value is let through, so that a validated session (every key filled in, as tools and tests
    write it back to a file) validates again."""
    for section, (disc, applies) in KIND_KEYS.items():
        raw = data.get(section)
        if not isinstance(raw, Mapping):
            continue
        chosen = cfg[section][disc]
        defaults = {f.name: f.default for f in SECTION_FIELDS[section]}
        for key in raw:
            kinds = applies.get(key)
            if kinds is not None and chosen not in kinds and cfg[section][key] != defaults[key]:
                which = " or ".join(repr(k) for k in kinds)
                given = "" if disc in raw else " (the default)"
                raise ConfigError(
                    f"session.{section}.{key}: applies to {disc} {which}, but {disc} is {chosen!r}{given}"
                )


def validate_session(data: Mapping[str, Any] | None) -> dict[str, Any]:
    """Validated session mapping with defaults filled in."""
    cfg = validate(data, SESSION_SCHEMA, "session")
    _check_kind_keys(data or {}, cfg)
    if "stopper" in cfg["model_overrides"]:  # the wing model's default stopper position
        raise ConfigError(
            "session.model_overrides.stopper: not settable in a session: the stopper's position is the "
            "plant's state, moved by the stopper node (the mass would fly deployed while reported stowed)"
        )
    a = cfg["airspeed"]
    if a["kind"] == "ramp" and not a["ramp_end_s"] > a["ramp_start_s"]:
        raise ConfigError(
            "session.airspeed.ramp_end_s: expected a time after ramp_start_s, "
            f"got {a['ramp_end_s']} <= {a['ramp_start_s']}"
        )
    if a["kind"] == "steps" and not a["steps"]:
        raise ConfigError(
            "session.airspeed.steps: expected at least one [t_s, airspeed_m_s] for kind 'steps'"
        )
    p = cfg["plant"]
    if p["sensor_period_ns"] % p["dt_ns"]:
        raise ConfigError(
            f"session.plant.sensor_period_ns: expected a multiple of dt_ns ({p['dt_ns']}), "
            f"got {p['sensor_period_ns']}"
        )
    return cfg


def load_session(
    path: str | Path | None = None, overrides: Mapping[str, Any] | None = None
) -> dict[str, Any]:
    """Read and validate a session file (``None``: the built-in default), then apply nested ``overrides``.

    An override that changes the airspeed ``kind`` or the gust ``type`` drops the file's keys of that section
    that do not apply to the new one (``--ramp-m-s`` on a file with a constant ``airspeed_m_s``).
    """
    data = load_yaml(BUILTIN_SESSION if path is None else path)
    merged = copy.deepcopy(data)
    for key, value in (overrides or {}).items():
        if isinstance(value, Mapping) and isinstance(merged.get(key), Mapping):
            sub = dict(merged[key])
            disc, applies = KIND_KEYS.get(key, ("", {}))
            if disc in value:
                sub = {k: v for k, v in sub.items() if value[disc] in applies.get(k, (value[disc],))}
            sub.update(value)
            merged[key] = sub
        else:
            merged[key] = value
    return validate_session(merged)


def _schedule_grid(a: dict[str, Any], step_m_s: float = 2.5, margin_m_s: float = 7.5) -> list[float]:
    """Design airspeeds covering the profile (2.5 m/s apart, 7.5 m/s beyond both ends, >= 0)."""
    if a["kind"] == "constant":
        lo = hi = a["airspeed_m_s"]
    elif a["kind"] == "ramp":
        lo, hi = sorted((a["start_m_s"], a["end_m_s"]))
    else:
        speeds = [v for _, v in a["steps"]]
        lo, hi = min(speeds), max(speeds)
    start = max(step_m_s, step_m_s * round((lo - margin_m_s) / step_m_s))  # the LQG needs airspeed > 0
    n = round((hi + margin_m_s - start) / step_m_s)
    return [start + step_m_s * i for i in range(n + 1)]


def _sensor_names(cfg: dict[str, Any]) -> list[str]:
    return [s["name"] for s in cfg["sensors"]]


def _check_model_values(cfg: dict[str, Any]) -> None:
    """Refuse the session values only the model can check (the listed lasers, the initial state's length),
    with one line naming the key, before any node starts (the plant would raise them as tracebacks)."""
    model, overrides = cfg["model"], cfg["model_overrides"]
    if cfg["sensors"]:
        try:
            have = laser_names(model, overrides)
        except ConfigError as exc:
            raise ConfigError(f"session.{exc}") from None
        for i, s in enumerate(cfg["sensors"]):
            if s["name"] in _sensor_names(cfg)[:i]:
                raise ConfigError(f"session.sensors[{i}].name: laser {s['name']!r} is listed twice")
            if s["name"] not in have:
                raise ConfigError(
                    f"session.sensors[{i}].name: unknown laser {s['name']!r}; the model has {', '.join(have)}"
                )
    init = cfg["plant"]["initial_state"]
    if init:
        try:
            n = load_node_model(model, overrides).state_space(0.0).n_states
        except ConfigError as exc:
            raise ConfigError(f"session.{exc}") from None
        if len(init) != n:
            raise ConfigError(
                f"session.plant.initial_state: expected {n} values (the model's states; [] for zero), "
                f"got {len(init)}"
            )


def node_parameters(cfg: dict[str, Any], sensors: list[str] | None = None) -> dict[str, dict[str, Any]]:
    """Parameters of the plant_sim, controller and stopper nodes for a validated session.

    ``sensors`` are the laser names when the session lists none (the model's, found by the caller). The
    listed lasers and the initial state are checked against the model here (one-line errors).
    """
    _check_model_values(cfg)
    names = _sensor_names(cfg) or list(sensors or [])
    gust = dict(cfg["gust"])
    gust["seed"] = cfg["seed"] + 1

    def common() -> dict[str, Any]:
        return {"model": cfg["model"], "model_overrides": copy.deepcopy(cfg["model_overrides"])}

    plant: dict[str, Any] = {
        **common(),
        "airspeed": dict(cfg["airspeed"]),
        "gust": gust,
        "lasers": [dict(s) for s in cfg["sensors"]],
        "seed": cfg["seed"],
        "duration_s": cfg["duration_s"],
        "statistics_start_s": min(cfg["suppression"]["settle_s"], 0.5 * cfg["duration_s"]),
    }
    a = cfg["airspeed"]
    v0 = (
        a["airspeed_m_s"]
        if a["kind"] == "constant"
        else a["start_m_s"]
        if a["kind"] == "ramp"
        else a["steps"][0][1]
    )
    controller: dict[str, Any] = {
        **common(),
        "initial_airspeed_m_s": v0,
        "gust_rms_rad": cfg["gust"]["rms_rad"],
        "sensors": [],
    }
    stopper: dict[str, Any] = {**common(), "sensors": names}
    out = {"plant_sim": plant, "controller": controller, "stopper": stopper}
    for section, keys in NODE_KEYS.items():  # the session keys that are node parameters, copied over
        for key, node, param in keys:
            out[node][param] = copy.deepcopy(cfg[section][key])
    if not cfg["controller"]["enabled"]:
        controller["mode"] = "off"
    if not controller["schedule_airspeeds_m_s"]:
        grid = _schedule_grid(a)
        if cfg["stopper"]["enabled"]:  # a speed-down goes below the profile: designs down to its target
            grid = extend_down(grid, cfg["stopper"]["speed_down_target_m_s"])
        controller["schedule_airspeeds_m_s"] = grid
    check_monitored(cfg["stopper"]["monitored_sensors"], names, "session.stopper.monitored_sensors")
    for key in ("sensor_period_ns", "stopper_travel_time_s"):  # the plant's, for the stopper's supervisor
        stopper[key] = plant[key]
    for name, params in out.items():
        validate(params, _NODES[name].PARAMETERS, name)  # the translation must satisfy the node schemas
    return out
