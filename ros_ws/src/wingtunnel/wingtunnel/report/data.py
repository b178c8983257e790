"""Read what a session report shows out of a bag: time series as numpy arrays, events, parameters.

:func:`load_session` reads only the topics the report plots (never ``/wing/true_state`` or ``/clock``) with
:class:`~wingtunnel.bags.reader.BagReader` and returns a :class:`SessionData`. Every series is on the
bag's log time in seconds from the first message (``t0_ns``). A topic that is absent or empty gives an empty
series; the plotting code turns that into a "no data" panel.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from wingtunnel.errors import ConfigError
from wingtunnel.msgs.topics import COMMAND_NAMES, LASER_PATTERN

__all__ = [
    "DEFAULT_FLAP_LIMIT_RAD",
    "DEFAULT_PIEZO_LIMIT_V",
    "DeployEvent",
    "LoopSeries",
    "Series",
    "SessionData",
    "load_session",
    "range_displacement_m",
]

DEFAULT_PIEZO_LIMIT_V = 200.0
"""Piezo drive limit when the bag does not state plant_sim's ``piezo_limit_v``."""
DEFAULT_FLAP_LIMIT_RAD = math.radians(1.0)
"""Flap command limit when the bag does not state plant_sim's ``flap_limit_rad``."""

LASER_PREFIX = LASER_PATTERN.split("{", 1)[0]
READ_TOPICS_FIXED = ("/tunnel/airspeed", "/tunnel/speed_request", "/wing/command", "/wing/actuators",
                     "/stopper/command", "/stopper/state", "/safety/state", "/diagnostics")

FloatArray = NDArray[np.float64]


def _empty() -> FloatArray:
    return np.zeros(0, dtype=np.float64)


@dataclass
class Series:
    """One scalar time series: ``t_s`` [s from the bag start] and ``values`` (unit in the owner's name)."""

    t_s: FloatArray = field(default_factory=_empty)
    values: FloatArray = field(default_factory=_empty)

    def __len__(self) -> int:
        return int(self.t_s.size)

    @staticmethod
    def of(t: list[float], v: list[float]) -> Series:
        return Series(np.asarray(t, dtype=np.float64), np.asarray(v, dtype=np.float64))


@dataclass
class LoopSeries:
    """Loop timing of one node from ``/diagnostics`` (one point per diagnostics message, values in us)."""

    node: str
    t_s: FloatArray
    values_us: dict[str, FloatArray]


@dataclass(frozen=True)
class DeployEvent:
    """The stopper deploy: when (log time, s from bag start) and why (safety state cause, may be empty)."""

    t_s: float
    cause: str
    sensor: str = ""


@dataclass
class SessionData:
    """Everything the report draws, from one bag.

    Attributes
    ----------
    bag
        The bag path as given.
    t0_ns
        Log time of the bag start (``starting_time`` or the first message); series are relative to it.
    duration_s
        Bag duration (last minus first log time).
    airspeed_m_s, speed_request_m_s
        ``/tunnel/airspeed`` and ``/tunnel/speed_request`` ``twist.linear.x``.
    laser_displacement_m
        Per sensor: ``range - (min_range + max_range) / 2`` (the displacement convention of the sensors
        and the safety supervisor); out-of-range readings (+/-inf) become NaN.
    laser_stamp_ns
        Per sensor: the header stamp of each sample (its instant), as ``laser_displacement_m``.
    statistics_start_ns
        Stamp from which the session's statistics (its suppression block) run: plant_sim's
        ``sim_start_ns`` (on its ``/diagnostics``) plus its ``statistics_start_s``; ``None`` when the bag
        does not say (then the report's RMS and PSD are over the whole bag, and say so).
    laser_sample_rate_hz
        Per sensor: the rate it was sampled at, from its header stamps (1 / the median step between distinct
        stamps). The PSD and the spectrogram use it: log times come in bursts when the plant or the recorder
        ran late (seen: log times whose median step gave 1091 Hz for a 1 kHz laser, on a busy machine).
    commands, actuators
        ``/wing/command`` and ``/wing/actuators`` positions per joint name (V for piezos, rad for the flap).
    command_latency_s
        ``/wing/command`` log time minus its header stamp (sample time of the measurement it came from).
    stopper_position
        ``/stopper/state`` fraction 0 (stowed) .. 1 (deployed).
    stopper_command
        ``/stopper/command`` ``stopper_deploy`` 0/1.
    deploy
        First deploy (command 0 -> 1), with the cause from ``/safety/state``, or ``None``.
    safety_states
        ``(t_s, state, cause)`` at every change of the safety state machine.
    loops
        Loop timing per node from ``/diagnostics``.
    topic_counts
        Messages per topic in the bag (all topics, from the MCAP statistics).
    session_info, node_parameters
        ``wingtunnel_session`` metadata and per-node resolved parameters (JSON decoded).
    piezo_limit_v, flap_limit_rad, limits_source
        Actuator limits from plant_sim's parameters, else (as the plant does) the model's own / the control
        package's table, else 200 V / 1 deg; ``limits_source`` says which.
    """

    bag: Path
    t0_ns: int = 0
    duration_s: float = 0.0
    airspeed_m_s: Series = field(default_factory=Series)
    speed_request_m_s: Series = field(default_factory=Series)
    laser_displacement_m: dict[str, Series] = field(default_factory=dict)
    laser_sample_rate_hz: dict[str, float] = field(default_factory=dict)
    laser_stamp_ns: dict[str, NDArray[np.int64]] = field(default_factory=dict)
    statistics_start_ns: int | None = None
    commands: dict[str, Series] = field(default_factory=dict)
    actuators: dict[str, Series] = field(default_factory=dict)
    command_latency_s: Series = field(default_factory=Series)
    stopper_position: Series = field(default_factory=Series)
    stopper_command: Series = field(default_factory=Series)
    deploy: DeployEvent | None = None
    safety_states: list[tuple[float, str, str]] = field(default_factory=list)
    loops: dict[str, LoopSeries] = field(default_factory=dict)
    topic_counts: dict[str, int] = field(default_factory=dict)
    topic_types: dict[str, str] = field(default_factory=dict)
    session_info: dict[str, Any] = field(default_factory=dict)
    node_parameters: dict[str, dict[str, Any]] = field(default_factory=dict)
    piezo_limit_v: float = DEFAULT_PIEZO_LIMIT_V
    flap_limit_rad: float = DEFAULT_FLAP_LIMIT_RAD
    limits_source: str = "defaults"

    def in_statistics_window(self, sensor: str) -> NDArray[np.bool_] | None:
        """Which samples of ``sensor`` lie in the session's statistics window (``None``: not known)."""
        stamps = self.laser_stamp_ns.get(sensor)
        if self.statistics_start_ns is None or stamps is None:
            return None
        return np.asarray(stamps >= self.statistics_start_ns)

    def statistics_window_label(self) -> str:
        """What the report's laser RMS and PSD are computed over."""
        if self.statistics_start_ns is None:
            return "whole bag (it does not record the plant's start): start-up included"
        settle = self.node_parameters.get("plant_sim", {}).get("statistics_start_s", math.nan)
        return (f"from {float(settle):.2f} s of simulated time to the end (plant_sim.statistics_start_s), "
                "as the session summary")

    @property
    def sensors(self) -> list[str]:
        """Laser sensors present, tip sensors first."""
        return sorted(self.laser_displacement_m, key=lambda s: (not s.startswith("tip"), s))


def range_displacement_m(range_m: float, min_range_m: float, max_range_m: float) -> float:
    """Laser displacement [m] of a Range reading, ``range - (min + max) / 2``; NaN when out of range."""
    if not math.isfinite(range_m):
        return math.nan
    return float(range_m) - 0.5 * (float(min_range_m) + float(max_range_m))


def _stamp_rate_hz(stamps_ns: list[int]) -> float:
    """1 / the median step between distinct stamps (NaN with fewer than two)."""
    steps = np.diff(np.unique(np.asarray(stamps_ns, dtype=np.int64))).astype(np.float64)  # exact ns steps
    return 1e9 / float(np.median(steps)) if steps.size else math.nan


def _stamp_ns(msg: Any) -> int:
    st = msg.header.stamp
    return int(st.sec) * 1_000_000_000 + int(st.nanosec)


def _int_or_none(text: str | None) -> int | None:
    try:
        return int(text) if text is not None else None
    except ValueError:  # "None": the plant had not started
        return None


def _json_or_text(text: str) -> Any:
    try:
        return json.loads(text)
    except (TypeError, ValueError):
        return text


def _loop_key(status_name: str, hardware_id: str) -> str:
    return hardware_id or status_name.split(":", 1)[0].strip() or status_name


def _float(text: str) -> float:
    try:
        return float(text)
    except (TypeError, ValueError):
        return math.nan


class _Acc:
    """Accumulates lists while reading, converted to arrays at the end."""

    def __init__(self) -> None:
        self.t: list[float] = []
        self.v: list[float] = []

    def add(self, t: float, v: float) -> None:
        self.t.append(t)
        self.v.append(v)

    def series(self) -> Series:
        return Series.of(self.t, self.v)


LOOP_KEYS = ("jitter_p99_us", "jitter_max_us", "lateness_p99_us", "exec_p99_us", "latency_p99_us",
             "latency_max_us", "command_latency_p99_us")


def _number(value: Any) -> float | None:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and value > 0
    return float(value) if ok else None


def _resolve_limits(data: SessionData, resolve_model: bool) -> None:
    """Actuator limits as the plant applied them: its parameters, else the model's / the control table's."""
    plant = data.node_parameters.get("plant_sim", {})
    piezo, flap = _number(plant.get("piezo_limit_v")), _number(plant.get("flap_limit_rad"))
    data.limits_source = "plant_sim parameters"
    if piezo is None or flap is None:
        table: dict[str, float] = {}
        if resolve_model:
            from wingtunnel.report.modes import model_actuator_limits

            table = model_actuator_limits(data)
            data.limits_source = "model / control defaults"
        else:
            data.limits_source = "defaults"
        if piezo is None:
            piezo = table.get("piezo_inboard", DEFAULT_PIEZO_LIMIT_V)
        if flap is None:
            flap = table.get("flap", DEFAULT_FLAP_LIMIT_RAD)
    data.piezo_limit_v, data.flap_limit_rad = float(piezo), float(flap)


def load_session(bag: Path | str, *, resolve_model: bool = True) -> SessionData:
    """Read the report's data out of the bag directory (or ``.mcap`` file) ``bag``.

    ``resolve_model``: when plant_sim's parameters leave the actuator limits unset (the plant then takes
    the model's), load the bag's model for them; ``False`` uses 200 V / 1 deg.

    Raises
    ------
    ConfigError
        One line when ``bag`` is not a readable bag.
    """
    from mcap.exceptions import McapError

    from wingtunnel.bags.reader import BagReader

    path = Path(bag)
    reader = BagReader(path)  # ConfigError for a missing path / a directory without .mcap
    try:
        topics = reader.topics
        stats = reader.statistics
        records = reader.mcap_metadata()
    except ConfigError:
        raise
    except (McapError, ValueError, EOFError, OSError) as exc:
        raise ConfigError(f"bag {str(path)!r}: not a readable MCAP bag "
                          f"({type(exc).__name__}: {exc})") from None
    data = SessionData(bag=path)
    data.topic_counts = {n: t.message_count for n, t in topics.items()}
    data.topic_types = {n: t.typename for n, t in topics.items()}
    meta = reader.metadata
    have = stats.message_count > 0
    start_ns = int(stats.message_start_time) if have else 0
    if meta is not None:
        start_ns = min(start_ns, int(meta.starting_time_ns)) if have else int(meta.starting_time_ns)
    data.t0_ns = start_ns
    data.duration_s = max(0.0, (int(stats.message_end_time) - start_ns) * 1e-9) if have else 0.0
    data.session_info = {k: _json_or_text(v) for k, v in records.get("wingtunnel_session", {}).items()}
    params: dict[str, dict[str, Any]] = {}
    for node, text in records.get("wingtunnel_node_parameters", {}).items():
        value = _json_or_text(text)
        params[node] = value if isinstance(value, dict) else {"value": value}
    if meta is not None:
        prefix = "wingtunnel_node_parameters."
        for key, text in meta.custom_data.items():
            if key.startswith(prefix) and key[len(prefix):] not in params:
                value = _json_or_text(text)
                params[key[len(prefix):]] = value if isinstance(value, dict) else {"value": value}
            elif not key.startswith(prefix):
                data.session_info.setdefault(key, _json_or_text(text))
    data.node_parameters = params

    wanted = [t for t in topics if t in READ_TOPICS_FIXED or t.startswith(LASER_PREFIX)]
    airspeed, request, latency, stop_pos, stop_cmd = _Acc(), _Acc(), _Acc(), _Acc(), _Acc()
    lasers: dict[str, _Acc] = {}
    laser_stamps: dict[str, list[int]] = {}
    commands: dict[str, _Acc] = {}
    actuators: dict[str, _Acc] = {}
    loops: dict[str, tuple[list[float], dict[str, list[float]]]] = {}
    deploy_t: float | None = None
    safety_last: tuple[str, str] | None = None
    cause_at_deploy = ("", "")
    first_cause: tuple[str, str] | None = None
    sim_start_ns: int | None = None
    try:
        for m in reader.messages(wanted):
            t = (m.log_time_ns - start_ns) * 1e-9
            msg = m.msg
            topic = m.topic
            if topic.startswith(LASER_PREFIX):
                sensor = topic[len(LASER_PREFIX):]
                lasers.setdefault(sensor, _Acc()).add(
                    t, range_displacement_m(msg.range, msg.min_range, msg.max_range))
                laser_stamps.setdefault(sensor, []).append(_stamp_ns(msg))
            elif topic == "/tunnel/airspeed":
                airspeed.add(t, float(msg.twist.linear.x))
            elif topic == "/tunnel/speed_request":
                request.add(t, float(msg.twist.linear.x))
            elif topic in ("/wing/command", "/wing/actuators"):
                target = commands if topic == "/wing/command" else actuators
                for name, pos in zip(msg.name, msg.position, strict=False):
                    target.setdefault(str(name), _Acc()).add(t, float(pos))
                if topic == "/wing/command":
                    latency.add(t, (m.log_time_ns - _stamp_ns(msg)) * 1e-9)
            elif topic == "/stopper/state":
                for name, pos in zip(msg.name, msg.position, strict=False):
                    if name == "stopper_position":
                        stop_pos.add(t, float(pos))
            elif topic == "/stopper/command":
                for name, pos in zip(msg.name, msg.position, strict=False):
                    if name == "stopper_deploy":
                        stop_cmd.add(t, float(pos))
                        if pos >= 0.5 and deploy_t is None:
                            deploy_t = t
            elif topic == "/safety/state":
                for st in msg.status:
                    kv = {k.key: k.value for k in st.values}
                    state = kv.get("state", st.message)
                    cause = kv.get("cause", "")
                    if cause and first_cause is None:
                        first_cause = (cause, kv.get("sensor", ""))
                    if (state, cause) != safety_last:
                        data.safety_states.append((t, state, cause))
                        safety_last = (state, cause)
                    if deploy_t is not None and not cause_at_deploy[0] and cause:
                        cause_at_deploy = (cause, kv.get("sensor", ""))
            elif topic == "/diagnostics":
                for st in msg.status:
                    kv = {k.key: k.value for k in st.values}
                    if sim_start_ns is None and st.hardware_id == "plant_sim":
                        sim_start_ns = _int_or_none(kv.get("sim_start_ns"))
                    if not any(k in kv for k in LOOP_KEYS):
                        continue
                    ts, vals = loops.setdefault(_loop_key(st.name, st.hardware_id), ([], {}))
                    ts.append(t)
                    for k in LOOP_KEYS:
                        if k in kv:
                            vals.setdefault(k, [math.nan] * (len(ts) - 1)).append(_float(kv[k]))
                    for lst in vals.values():
                        if len(lst) < len(ts):
                            lst.append(math.nan)
    except ConfigError:
        raise
    except (McapError, ValueError, EOFError, KeyError) as exc:
        raise ConfigError(f"bag {str(path)!r}: cannot read messages ({type(exc).__name__}: {exc}); "
                          f"try `wingtunnel bag repair`") from None

    data.airspeed_m_s = airspeed.series()
    data.speed_request_m_s = request.series()
    data.laser_displacement_m = {s: a.series() for s, a in lasers.items()}
    data.laser_sample_rate_hz = {s: _stamp_rate_hz(st) for s, st in laser_stamps.items()}
    data.laser_stamp_ns = {s: np.asarray(st, dtype=np.int64) for s, st in laser_stamps.items()}
    settle = params.get("plant_sim", {}).get("statistics_start_s")
    if sim_start_ns is not None and isinstance(settle, (int, float)) and 0 <= settle < math.inf:
        data.statistics_start_ns = sim_start_ns + round(settle * 1e9)
    order = {n: i for i, n in enumerate(COMMAND_NAMES)}
    data.commands = {n: commands[n].series() for n in sorted(commands, key=lambda n: order.get(n, 99))}
    data.actuators = {n: actuators[n].series() for n in sorted(actuators, key=lambda n: order.get(n, 99))}
    data.command_latency_s = latency.series()
    data.stopper_position = stop_pos.series()
    data.stopper_command = stop_cmd.series()
    if deploy_t is not None:
        cause, sensor = cause_at_deploy if cause_at_deploy[0] else (first_cause or ("", ""))
        data.deploy = DeployEvent(deploy_t, cause, sensor)
    _resolve_limits(data, resolve_model)
    data.loops = {node: LoopSeries(node, np.asarray(ts, dtype=np.float64),
                                   {k: np.asarray(v, dtype=np.float64) for k, v in vals.items()})
                  for node, (ts, vals) in loops.items()}
    return data


def flatten_parameters(params: Mapping[str, Any], prefix: str = "") -> list[tuple[str, str]]:
    """``{"a": {"b": 1}}`` -> ``[("a.b", "1")]`` for the HTML parameter table."""
    out: list[tuple[str, str]] = []
    for key in sorted(params):
        value = params[key]
        name = f"{prefix}{key}"
        if isinstance(value, Mapping) and value:
            out.extend(flatten_parameters(value, name + "."))
        else:
            out.append((name, json.dumps(value) if not isinstance(value, str) else value))
    return out
