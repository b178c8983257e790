"""Configuration schema of the safety supervisor (one section per trigger).

Every key carries its unit; :func:`validate_safety_config` fills the defaults and raises a one-line
:class:`~wingtunnel.errors.ConfigError` naming the bad key and its accepted range. The defaults and the
reasons for them are documented in docs/safety.md.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from wingtunnel.config.schema import Field, validate
from wingtunnel.errors import ConfigError

__all__ = ["CAUSES", "REACTIONS", "SAFETY_SCHEMA", "validate_safety_config"]

REACTIONS = ("deploy", "fault")
"""Reaction of a watchdog: ``deploy`` the stopper (and slow down), or go to ``fault`` (slow down only)."""

CAUSES = (
    "displacement_limit",
    "growth",
    "airspeed",
    "controller_timeout",
    "sensor_timeout",
    "sensor_invalid",
    "manual",
    "stopper_timeout",
)
"""Every cause name the supervisor can report."""


def _unique_names(names: list[str]) -> str | None:
    if not names:
        return "expected at least one sensor name"
    if len(set(names)) != len(names):
        return f"sensor names must be unique, got {names!r}"
    return None


_DISPLACEMENT = (
    Field("enabled", bool, True, doc="displacement-limit trigger on"),
    Field(
        "limit_m",
        float,
        0.04,
        gt=0,
        doc="|displacement| limit (0.04 m: the lasers' +/-50 mm range less the growth during a deploy up to "
        "1.10 x the stowed flutter speed, safety/headroom.py)",
    ),
    Field(
        "persistence_samples",
        int,
        3,
        ge=1,
        le=1000,
        doc="consecutive samples of one sensor beyond the limit before it fires",
    ),
)

_GROWTH = (
    Field("enabled", bool, True, doc="growth/damping trigger on"),
    Field("sensors", "list", None, item=str, nullable=True, doc="sensors monitored (default: all sensors)"),
    Field("decimation", int, 5, ge=1, le=100, doc="block-average decimation of the laser samples"),
    Field("ar_order", int, 8, ge=2, le=16, doc="order of the recursive AR model"),
    Field("window_s", float, 1.0, gt=0, le=60, doc="time constant of the exponential forgetting window"),
    Field("highpass_hz", float, 0.5, gt=0, doc="DC-blocker corner (removes static deflection)"),
    Field("band_min_hz", float, 2.0, gt=0, doc="lowest modal frequency considered"),
    Field("band_max_hz", float, 40.0, gt=0, doc="highest modal frequency considered"),
    Field(
        "zeta_deploy",
        float,
        -0.01,
        gt=-1,
        lt=1,
        doc="deploy when the least damped modal damping ratio is below this",
    ),
    Field(
        "min_amplitude_m",
        float,
        1e-3,
        gt=0,
        doc="windowed RMS*sqrt(2) the response must exceed (no decisions on sensor noise)",
    ),
    Field("require_envelope_growth", bool, True, doc="also require a positive log-envelope slope"),
    Field("envelope_block_s", float, 0.1, gt=0, le=10, doc="block length of the envelope estimator"),
    Field("envelope_blocks", int, 10, ge=3, le=200, doc="blocks in the envelope regression window"),
    Field("min_growth_rate_1_s", float, 0.0, doc="envelope growth rate that counts as growing"),
    Field("baseline_s", float, 20.0, gt=0, le=3600, doc="time constant of the slow (baseline) RMS"),
    Field(
        "min_amplitude_ratio",
        float,
        1.5,
        ge=0,
        doc="windowed RMS / baseline RMS the response must exceed (0: off)",
    ),
    Field(
        "ratio_during_warmup",
        bool,
        True,
        doc="require min_amplitude_ratio also before the baseline holds baseline_s of history (false: "
        "catch a divergence present from the start early, at more false alarms near flutter)",
    ),
    Field("eval_period_s", float, 0.02, gt=0, le=1, doc="period of the damping evaluation"),
    Field(
        "min_sensors",
        int,
        1,
        ge=1,
        le=64,
        doc="monitored sensors on which the condition must hold at once (capped at their number)",
    ),
    Field("persistence_evals", int, 3, ge=1, le=1000, doc="consecutive evaluations the condition must hold"),
)

_AIRSPEED = (
    Field("enabled", bool, True, doc="airspeed trigger on"),
    Field(
        "stowed_flutter_speed_m_s",
        float,
        None,
        gt=0,
        nullable=True,
        doc="open-loop flutter speed with the stopper stowed (null disables the trigger)",
    ),
    Field(
        "fraction",
        float,
        1.05,
        gt=0,
        le=2,
        doc="fires above fraction*stowed_flutter_speed_m_s while the controller is off/unhealthy",
    ),
    Field("persistence_samples", int, 10, ge=1, le=100000, doc="consecutive airspeed samples above"),
)

_CONTROLLER = (
    Field("enabled", bool, True, doc="controller command watchdog on"),
    Field("timeout_s", float, 0.1, gt=0, doc="longest allowed gap between controller commands"),
    Field("reaction", str, "deploy", choices=REACTIONS),
    Field(
        "startup_grace_s",
        float,
        2.0,
        ge=0,
        doc="a controller not heard from at all (no command, no diagnostics) counts as not OK only this long "
        "after the supervisor's first step (DDS discovery of the controller may lag the plant's)",
    ),
)

_SENSORS = (
    Field("enabled", bool, True, doc="sensor watchdog on"),
    Field("timeout_s", float, 0.1, gt=0, doc="longest allowed gap between samples of one sensor"),
    Field(
        "invalid_timeout_s",
        float,
        0.05,
        gt=0,
        doc="longest time a sensor may deliver only invalid (NaN/inf/out-of-range) readings",
    ),
    Field("min_valid_m", float, -0.05, doc="lowest plausible displacement"),
    Field("max_valid_m", float, 0.05, doc="highest plausible displacement"),
    Field("startup_grace_s", float, 0.1, ge=0, doc="time after the first step before the watchdog counts"),
    Field("reaction", str, "deploy", choices=REACTIONS),
)

_STOPPER = (
    Field("feedback", bool, True, doc="stopper position feedback from the plant is available"),
    Field("travel_time_s", float, 0.1, gt=0, doc="full-stroke travel time (used without feedback)"),
    Field("deploy_timeout_s", float, 0.5, gt=0, doc="deploy command to deployed, else fault"),
    Field("moving_fraction", float, 0.02, gt=0, lt=1, doc="position that counts as moving"),
    Field("deployed_fraction", float, 0.98, gt=0, le=1, doc="position that counts as deployed"),
)

_SPEED_DOWN = (
    Field("enabled", bool, True, doc="request a tunnel speed-down on deploy/fault"),
    Field("target_airspeed_m_s", float, 0.0, ge=0, doc="airspeed requested from the tunnel"),
)

SAFETY_SCHEMA: tuple[Field, ...] = (
    Field(
        "sensors",
        "list",
        ["tip_le", "tip_te"],
        item=str,
        check=_unique_names,
        doc="laser sensors, in the order of the step input arrays",
    ),
    Field("sample_rate_hz", float, 1000.0, gt=0, le=100000, doc="nominal laser sample rate"),
    Field("displacement", "dict", None, fields=_DISPLACEMENT),
    Field("growth", "dict", None, fields=_GROWTH),
    Field("airspeed", "dict", None, fields=_AIRSPEED),
    Field("controller_watchdog", "dict", None, fields=_CONTROLLER),
    Field("sensor_watchdog", "dict", None, fields=_SENSORS),
    Field("manual", "dict", None, fields=(Field("enabled", bool, True),)),
    Field("stopper", "dict", None, fields=_STOPPER),
    Field("speed_down", "dict", None, fields=_SPEED_DOWN),
)
"""Top-level schema of the supervisor configuration."""


def validate_safety_config(data: Mapping[str, Any] | None = None, where: str = "safety") -> dict[str, Any]:
    """Validate a safety configuration and fill in the defaults.

    Parameters
    ----------
    data
        Mapping following :data:`SAFETY_SCHEMA` (``None`` = all defaults).
    where
        Key prefix of error messages.

    Raises
    ------
    ConfigError
        One line naming the bad key and the accepted range.
    """
    cfg = validate(data, SAFETY_SCHEMA, where)
    g = cfg["growth"]
    fs = cfg["sample_rate_hz"]
    fs_dec = fs / g["decimation"]
    if not g["band_min_hz"] < g["band_max_hz"]:
        raise ConfigError(
            f"{where}.growth.band_max_hz: expected > band_min_hz ({g['band_min_hz']:g}), "
            f"got {g['band_max_hz']:g}"
        )
    if not g["band_max_hz"] < 0.5 * fs_dec:
        raise ConfigError(
            f"{where}.growth.band_max_hz: expected < half the decimated rate "
            f"({0.5 * fs_dec:g} Hz), got {g['band_max_hz']:g}"
        )
    if not g["highpass_hz"] < g["band_min_hz"]:
        raise ConfigError(
            f"{where}.growth.highpass_hz: expected < band_min_hz ({g['band_min_hz']:g}), "
            f"got {g['highpass_hz']:g}"
        )
    if g["window_s"] * fs_dec < 4 * g["ar_order"]:
        raise ConfigError(
            f"{where}.growth.window_s: expected >= {4 * g['ar_order'] / fs_dec:g} s "
            f"(4 AR orders of decimated samples), got {g['window_s']:g}"
        )
    if g["envelope_block_s"] * fs_dec < 1:
        raise ConfigError(
            f"{where}.growth.envelope_block_s: expected >= one decimated sample "
            f"({1 / fs_dec:g} s), got {g['envelope_block_s']:g}"
        )
    if g["sensors"] is not None:
        for name in g["sensors"]:
            if name not in cfg["sensors"]:
                raise ConfigError(
                    f"{where}.growth.sensors: unknown sensor {name!r}; known: " + ", ".join(cfg["sensors"])
                )
    sw = cfg["sensor_watchdog"]
    if not sw["min_valid_m"] < sw["max_valid_m"]:
        raise ConfigError(
            f"{where}.sensor_watchdog.max_valid_m: expected > min_valid_m "
            f"({sw['min_valid_m']:g}), got {sw['max_valid_m']:g}"
        )
    st = cfg["stopper"]
    if not st["moving_fraction"] < st["deployed_fraction"]:
        raise ConfigError(
            f"{where}.stopper.deployed_fraction: expected > moving_fraction "
            f"({st['moving_fraction']:g}), got {st['deployed_fraction']:g}"
        )
    return cfg
