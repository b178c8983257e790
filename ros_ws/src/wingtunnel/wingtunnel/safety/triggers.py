"""Deploy triggers on the measured signals: displacement limit, response growth, airspeed.

Each trigger has a fixed :attr:`cause` name, keeps its own fixed-size state and exposes two flags:

- ``fired``: the trigger condition has been met for its persistence (the supervisor deploys on it);
- ``holding``: the raw condition is true at the latest input (an explicit reset is refused while it is).

Times are integer nanoseconds (exact comparisons, no floating-point drift).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from wingtunnel.safety.monitors import GrowthMonitor

__all__ = ["AirspeedTrigger", "DisplacementLimitTrigger", "GrowthTrigger"]


class DisplacementLimitTrigger:
    """``|displacement| > limit_m`` on one sensor for ``persistence_samples`` consecutive samples.

    A reading of ``+inf``/``-inf`` (beyond the measuring range, REP 117) counts as beyond the limit; a NaN
    or a reading flagged invalid neither counts nor breaks the run.

    Parameters
    ----------
    cfg
        The validated ``displacement`` section.
    n_sensors
        Number of laser sensors.
    """

    cause = "displacement_limit"

    def __init__(self, cfg: Mapping[str, Any], n_sensors: int) -> None:
        self.enabled = bool(cfg["enabled"])
        self.limit_m = float(cfg["limit_m"])
        self.persistence = int(cfg["persistence_samples"])
        self._count = [0] * n_sensors  # fixed size, one slot per sensor
        self._over = [False] * n_sensors
        self.fired = False
        self.sensor: int | None = None

    def reset(self) -> None:
        for i in range(len(self._count)):
            self._count[i] = 0
            self._over[i] = False
        self.fired = False
        self.sensor = None

    @property
    def holding(self) -> bool:
        return self.enabled and any(self._over)

    def push(self, i: int, value_m: float, valid: bool) -> None:
        """Add the reading of sensor ``i``."""
        if not self.enabled:
            return
        if valid and value_m == value_m:
            over = abs(value_m) > self.limit_m  # +/-inf is > limit
        elif math.isinf(value_m):
            over = True
        else:
            return
        self._over[i] = over
        if over:
            c = self._count[i] + 1
            self._count[i] = c
            if c >= self.persistence and not self.fired:
                self.fired = True
                self.sensor = i
        else:
            self._count[i] = 0


class GrowthTrigger:
    """Diverging response seen by the AR damping estimate (and the envelope growth) of any sensor.

    Every ``eval_period_s`` each monitored sensor's :class:`~wingtunnel.safety.monitors.GrowthMonitor` is
    evaluated; the condition of a sensor is::

        ready and amplitude_m >= min_amplitude_m and damping_ratio < zeta_deploy
            and (not require_envelope_growth or envelope_growth_1_s > min_growth_rate_1_s)
            and (amplitude_ratio >= min_amplitude_ratio
                 or (not ratio_during_warmup and not baseline_ready))

    (``ratio_during_warmup: false`` waives the baseline ratio until the slow window holds ``baseline_s`` of
    history: a response diverging since the start of monitoring keeps pace with its own short past, so it is
    caught only by the displacement limit; the waiver catches it early but raised the false alarms near the
    flutter speed ~2.5x, mostly in the first ``baseline_s``: 10 of 20 runs against 4 at 0.98 U_f,
    docs/safety.md)

    and the trigger fires when it held on at least ``min_sensors`` sensors at once for ``persistence_evals``
    consecutive evaluations (a real flutter mode shows on every tip sensor; an estimator outlier on one
    sensor rarely coincides with one on another).

    Parameters
    ----------
    cfg
        The validated ``growth`` section.
    sensors
        All sensor names (the order of the supervisor's input arrays).
    sample_rate_hz
        Nominal laser sample rate.
    """

    cause = "growth"

    def __init__(self, cfg: Mapping[str, Any], sensors: Sequence[str], sample_rate_hz: float) -> None:
        self.enabled = bool(cfg["enabled"])
        names = list(cfg["sensors"]) if cfg["sensors"] is not None else list(sensors)
        self.sensor_index = [list(sensors).index(n) for n in names]
        self.names = names
        self._slot = {s: k for k, s in enumerate(self.sensor_index)}
        self.monitors = [
            GrowthMonitor(
                sample_rate_hz,
                decimation=cfg["decimation"],
                ar_order=cfg["ar_order"],
                window_s=cfg["window_s"],
                highpass_hz=cfg["highpass_hz"],
                band_min_hz=cfg["band_min_hz"],
                band_max_hz=cfg["band_max_hz"],
                envelope_block_s=cfg["envelope_block_s"],
                envelope_blocks=cfg["envelope_blocks"],
                baseline_s=cfg["baseline_s"],
            )
            for _ in names
        ]
        self.zeta_deploy = float(cfg["zeta_deploy"])
        self.min_amplitude_m = float(cfg["min_amplitude_m"])
        self.require_envelope = bool(cfg["require_envelope_growth"])
        self.min_growth = float(cfg["min_growth_rate_1_s"])
        self.min_ratio = float(cfg["min_amplitude_ratio"])
        self.waive_ratio_warmup = not bool(cfg["ratio_during_warmup"])
        self.eval_period_ns = round(cfg["eval_period_s"] * 1e9)
        self.persistence = int(cfg["persistence_evals"])
        self.min_sensors = min(int(cfg["min_sensors"]), len(names))
        self._count = 0
        self._joint = False
        self._cond = [False] * len(names)
        self._next_eval_ns: int | None = None
        self.fired = False
        self.sensor: int | None = None

    def reset(self) -> None:
        """Clear the fired flag and the persistence counts (the estimators keep running)."""
        self._count = 0
        self.fired = False
        self.sensor = None

    def restart(self) -> None:
        """Forget everything seen so far, estimators and baselines included (:meth:`reset` and every
        monitor's ``reset``; the next evaluation is scheduled afresh)."""
        self.reset()
        self._joint = False
        self._cond = [False] * len(self._cond)
        self._next_eval_ns = None
        for mon in self.monitors:
            mon.reset()

    @property
    def holding(self) -> bool:
        return self.enabled and self._joint

    def push(self, i: int, index: int, value_m: float, valid: bool) -> None:
        """Add raw sample number ``index`` of sensor ``i`` (ignored if ``i`` is not monitored)."""
        k = self._slot.get(i)
        if k is not None and self.enabled:
            self.monitors[k].push(index, value_m, valid)

    def update(self, t_ns: int) -> None:
        """Evaluate the estimators if an evaluation is due at ``t_ns``."""
        if not self.enabled:
            return
        nxt = self._next_eval_ns
        if nxt is not None and t_ns < nxt:
            return
        if nxt is None:
            self._next_eval_ns = t_ns + self.eval_period_ns
            return
        while nxt <= t_ns:
            nxt += self.eval_period_ns
        self._next_eval_ns = nxt
        n_true = 0
        best: int | None = None
        for k, m in enumerate(self.monitors):
            m.evaluate()
            cond = (
                m.amplitude_m >= self.min_amplitude_m
                and m.damping_ratio < self.zeta_deploy
                and (not self.require_envelope or m.envelope_growth_1_s > self.min_growth)
                and (
                    self.min_ratio <= 0
                    or m.amplitude_ratio >= self.min_ratio
                    or (self.waive_ratio_warmup and not m.baseline_ready)
                )
            )
            self._cond[k] = cond
            if cond:
                n_true += 1
                if best is None or m.damping_ratio < self.monitors[best].damping_ratio:
                    best = k
        self._joint = n_true >= self.min_sensors
        if self._joint:
            self._count += 1
            if self._count >= self.persistence and not self.fired and best is not None:
                self.fired = True
                self.sensor = self.sensor_index[best]
        else:
            self._count = 0

    def worst(self) -> GrowthMonitor:
        """The monitor with the lowest damping ratio at the last evaluation (for diagnostics)."""
        best = self.monitors[0]
        for m in self.monitors[1:]:
            if m.damping_ratio < best.damping_ratio or best.damping_ratio != best.damping_ratio:
                best = m
        return best


class AirspeedTrigger:
    """Airspeed above ``fraction * stowed_flutter_speed_m_s`` while the controller is not OK.

    Parameters
    ----------
    cfg
        The validated ``airspeed`` section (disabled when ``stowed_flutter_speed_m_s`` is null).
    """

    cause = "airspeed"

    def __init__(self, cfg: Mapping[str, Any]) -> None:
        uf = cfg["stowed_flutter_speed_m_s"]
        self.enabled = bool(cfg["enabled"]) and uf is not None
        self.threshold_m_s = float(cfg["fraction"]) * float(uf) if uf is not None else math.inf
        self.persistence = int(cfg["persistence_samples"])
        self._count = 0
        self._cond = False
        self.airspeed_m_s = math.nan
        self.fired = False

    def reset(self) -> None:
        self._count = 0
        self.fired = False

    @property
    def holding(self) -> bool:
        return self.enabled and self._cond

    def push(self, airspeed_m_s: float, controller_ok: bool) -> None:
        """Add an airspeed sample with the controller status at that time."""
        if not self.enabled:
            return
        self.airspeed_m_s = airspeed_m_s
        # a NaN airspeed is no evidence either way: it neither counts nor breaks the run
        if airspeed_m_s != airspeed_m_s:
            return
        self._cond = airspeed_m_s > self.threshold_m_s and not controller_ok
        if self._cond:
            self._count += 1
            if self._count >= self.persistence:
                self.fired = True
        else:
            self._count = 0

    def refresh(self, controller_ok: bool) -> None:
        """Re-evaluate the holding condition with a new controller status (no new airspeed)."""
        if self.enabled and self.airspeed_m_s == self.airspeed_m_s:
            self._cond = self.airspeed_m_s > self.threshold_m_s and not controller_ok
