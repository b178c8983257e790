"""Gain schedules: LQG designs on an airspeed grid, stowed and deployed stopper, in one file.

File format (``.npz``, NumPy's zip of arrays, loaded with ``allow_pickle=False``):

* ``header``: a JSON string — ``format`` (``"wingtunnel-gain-schedule"``), ``version``, ``model`` (name),
  ``config_hash`` (``model.config_hash``), ``speed_unit``, ``rate_hz``, ``design`` (the
  :class:`~wingtunnel.control.design.DesignParameters`), ``actuators``, ``sensors``, ``state_names``,
  ``configurations`` (``{"stowed": {"stopper_position": 0.0}, "deployed": {"stopper_position": 1.0}}``),
  ``airspeeds_m_s`` (the grid, shared by both configurations), ``interpolation`` (the rule below, as text)
  and ``arrays_sha256`` (digest of the arrays, so a damaged file is refused).
* ``<configuration>.<matrix>`` for ``matrix`` in ``Phi, Gamma, C, K, M``: the design at every grid airspeed
  stacked on a leading axis; ``u_limit`` and ``rate_limit_per_s`` once.

Interpolation at run time: **the whole compensator** (``Phi, Gamma, C, K`` and the update gains ``M`` of every
sensor subset) is interpolated element-wise, linearly in airspeed between the two neighbouring grid points
and linearly in the stopper position between the stowed (0) and the deployed (1) configuration. This is
meaningful because the models' states keep their physical meaning across airspeed and stopper position
(:mod:`wingtunnel.model.base`). Outside the grid the nearest end is used and ``in_range`` is False. Limits
are not interpolated.

Loading checks the format, version, array digest and, when given, the expected ``config_hash``, rate,
actuators and sensors; any mismatch is a one-line :class:`~wingtunnel.errors.ConfigError`.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from wingtunnel.control.design import DesignParameters, LQGDesign, design_lqg
from wingtunnel.control.lqg import LQGCompensator
from wingtunnel.errors import ConfigError, DesignError
from wingtunnel.model.base import AeroelasticModel

__all__ = ["DEFAULT_CONFIGURATIONS", "FORMAT", "VERSION", "GainSchedule", "build_schedule", "load_schedule",
           "save_schedule"]

FloatArray = NDArray[np.float64]

FORMAT = "wingtunnel-gain-schedule"
VERSION = 1
#: Stopper configurations of a schedule: name -> stopper position (0 stowed, 1 deployed).
DEFAULT_CONFIGURATIONS: dict[str, float] = {"stowed": 0.0, "deployed": 1.0}
_VARYING = ("Phi", "Gamma", "C", "K", "M")
_FIXED = ("u_limit", "rate_limit_per_s")
INTERPOLATION_TEXT = ("whole compensator (Phi, Gamma, C, K, M of every sensor subset) element-wise "
                      "linear in airspeed and in stopper position between stowed (0) and deployed (1); "
                      "clamped outside the grid; limits fixed")


def _digest(arrays: Mapping[str, FloatArray]) -> str:
    h = hashlib.sha256()
    for k in sorted(arrays):
        a = np.ascontiguousarray(arrays[k], dtype=np.float64)
        h.update(k.encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


@dataclass
class GainSchedule:
    """Designs on an airspeed grid for each stopper configuration (see module docstring)."""

    header: dict[str, Any]
    arrays: dict[str, FloatArray]
    _scratch: dict[str, FloatArray] = field(default_factory=dict, repr=False)

    # ------------------------------------------------------------------ facts
    @property
    def airspeeds_m_s(self) -> FloatArray:
        return np.asarray(self.header["airspeeds_m_s"], dtype=float)

    @property
    def config_hash(self) -> str:
        return str(self.header["config_hash"])

    @property
    def rate_hz(self) -> float:
        return float(self.header["rate_hz"])

    @property
    def actuators(self) -> tuple[str, ...]:
        return tuple(self.header["actuators"])

    @property
    def sensors(self) -> tuple[str, ...]:
        return tuple(self.header["sensors"])

    @property
    def configurations(self) -> dict[str, float]:
        return {k: float(v["stopper_position"]) for k, v in self.header["configurations"].items()}

    @property
    def params(self) -> DesignParameters:
        return DesignParameters.from_json(self.header["design"])

    # ------------------------------------------------------------------ interpolation
    def _weights(self, airspeed_m_s: float,
                 stopper_position: float) -> tuple[list[tuple[str, int, float]], bool]:
        grid = self.airspeeds_m_s
        u = float(airspeed_m_s)
        in_range = bool(grid[0] <= u <= grid[-1]) and math.isfinite(u)
        if not math.isfinite(u):
            u = float(grid[0])
        u = min(max(u, float(grid[0])), float(grid[-1]))
        if grid.size == 1:
            pts = [(0, 1.0)]
        else:
            i = int(np.clip(np.searchsorted(grid, u, side="right") - 1, 0, grid.size - 2))
            w = (u - grid[i]) / (grid[i + 1] - grid[i])
            pts = [(i, 1.0 - w), (i + 1, w)]
        confs = self.configurations
        names = sorted(confs, key=lambda k: confs[k])
        s = float(stopper_position)
        if len(names) == 1:
            cw = [(names[0], 1.0)]
        else:
            lo, hi = names[0], names[-1]
            s = min(max(s, confs[lo]), confs[hi])
            f = (s - confs[lo]) / (confs[hi] - confs[lo])
            cw = [(lo, 1.0 - f), (hi, f)]
        terms = [(c, i, wc * wi) for c, wc in cw for i, wi in pts if wc * wi != 0.0]
        return terms or [(cw[0][0], pts[0][0], 1.0)], in_range

    def interpolate_into(self, compensator: LQGCompensator, airspeed_m_s: float,
                         stopper_position: float = 0.0) -> bool:
        """Write the interpolated compensator into ``compensator.matrices`` in place; returns ``in_range``.

        The compensator's state estimate is kept (states have the same meaning at every grid point).
        """
        terms, in_range = self._weights(airspeed_m_s, stopper_position)
        for k in _VARYING:
            dst = compensator.matrices[k]
            tmp = self._scratch.get(k)
            if tmp is None or tmp.shape != dst.shape:
                tmp = self._scratch[k] = np.empty_like(dst)
            first = True
            for conf, i, w in terms:
                src = self.arrays[f"{conf}.{k}"][i]
                if first:
                    np.multiply(src, w, out=dst)
                    first = False
                else:
                    np.multiply(src, w, out=tmp)
                    np.add(dst, tmp, out=dst)
        compensator.refresh()
        return in_range

    def design_at(self, airspeed_m_s: float, stopper_position: float = 0.0) -> LQGDesign:
        """An :class:`LQGDesign` holding the interpolated matrices (allocates; for analysis and start-up)."""
        terms, _ = self._weights(airspeed_m_s, stopper_position)
        mats = {k: sum(w * self.arrays[f"{c}.{k}"][i] for c, i, w in terms) for k in _VARYING}
        n = len(self.header["state_names"])
        nan = np.full((n, n), np.nan)
        return LQGDesign(
            Phi=np.asarray(mats["Phi"]), Gamma=np.asarray(mats["Gamma"]), C=np.asarray(mats["C"]),
            K=np.asarray(mats["K"]), M=np.asarray(mats["M"]), P=nan, Z=nan,
            V=np.diag(np.asarray(self.header["measurement_noise_rms"], dtype=float) ** 2), Qd=nan,
            u_max=np.asarray(self.header["u_max"], dtype=float), u_limit=self.arrays["u_limit"].copy(),
            rate_limit_per_s=self.arrays["rate_limit_per_s"].copy(),
            state_names=tuple(self.header["state_names"]), actuators=self.actuators, sensors=self.sensors,
            rate_hz=self.rate_hz, airspeed_m_s=float(airspeed_m_s), stopper_position=float(stopper_position),
            params=self.params, config_hash=self.config_hash)

    def compensator(self, airspeed_m_s: float, stopper_position: float = 0.0) -> LQGCompensator:
        """A new :class:`LQGCompensator` at a condition (keep it; then use :meth:`interpolate_into`)."""
        return LQGCompensator(self.design_at(airspeed_m_s, stopper_position))


def build_schedule(model: AeroelasticModel, airspeeds_m_s: Sequence[float], params: DesignParameters, *,
                   configurations: Mapping[str, float] | None = None,
                   progress: Callable[[str], None] | None = None, rho_auto: bool = False) -> GainSchedule:
    """Design at every grid airspeed for every stopper configuration (any failure is a DesignError).

    ``rho_auto``: each grid point and configuration chooses its own rho
    (:func:`wingtunnel.control.autorho.choose_rho`; ``params.rho`` is ignored), the choices go into the
    header (``rho_auto``), and the interpolated schedule is checked for stability between the grid points and
    along the stopper travel (:func:`~wingtunnel.control.autorho.check_schedule_stability`).
    """
    grid = np.asarray(sorted(float(u) for u in airspeeds_m_s))
    if grid.size == 0 or np.any(np.diff(grid) <= 0):
        raise DesignError("airspeeds: expected one or more distinct airspeeds")
    confs = dict(DEFAULT_CONFIGURATIONS if configurations is None else configurations)
    arrays: dict[str, FloatArray] = {}
    first: LQGDesign | None = None
    choices: dict[str, list[dict[str, Any]]] = {}
    for conf, pos in confs.items():
        stack: dict[str, list[FloatArray]] = {k: [] for k in _VARYING}
        for u in grid:
            try:
                if rho_auto:
                    from wingtunnel.control.autorho import choose_rho

                    d, choice = choose_rho(model, float(u), params, stopper_position=pos)
                    choices.setdefault(conf, []).append(choice.as_dict())
                else:
                    d = design_lqg(model, float(u), params, stopper_position=pos)
            except DesignError as exc:
                raise DesignError(f"schedule: {conf} stopper at {u:g} {model.speed_unit}: {exc}") from None
            if progress is not None:
                progress(f"designed {conf} at {u:g} {model.speed_unit}")
            first = first or d
            for k in _VARYING:
                stack[k].append(getattr(d, k))
        for k in _VARYING:
            arrays[f"{conf}.{k}"] = np.stack(stack[k])
    assert first is not None
    for k in _FIXED:
        arrays[k] = np.asarray(getattr(first, k), dtype=float)
    header: dict[str, Any] = {
        "format": FORMAT, "version": VERSION, "model": model.name, "config_hash": model.config_hash,
        "speed_unit": model.speed_unit, "rate_hz": first.rate_hz, "design": params.to_json(),
        "actuators": list(first.actuators), "sensors": list(first.sensors),
        "state_names": list(first.state_names), "u_max": first.u_max.tolist(),
        "measurement_noise_rms": np.sqrt(np.diag(first.V)).tolist(),
        "configurations": {k: {"stopper_position": v} for k, v in confs.items()},
        "airspeeds_m_s": grid.tolist(), "interpolation": INTERPOLATION_TEXT,
        "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    if rho_auto:
        from wingtunnel.control.autorho import check_schedule_stability, criterion_text

        rhos = [c["rho"] for cs in choices.values() for c in cs]
        header["design"] = replace(params, rho=min(rhos)).to_json()
        header["rho_auto"] = {"criterion": criterion_text(), "choices": choices}
    header["arrays_sha256"] = _digest(arrays)
    sched = GainSchedule(header=header, arrays=arrays)
    if rho_auto:
        header["rho_auto"]["max_spectral_radius"] = check_schedule_stability(
            model, sched, stopper_positions=sorted(set(confs.values())))
    return sched


def save_schedule(schedule: GainSchedule, path: str | Path) -> Path:
    """Write ``schedule`` to ``path`` (``.npz`` appended if missing)."""
    p = Path(path)
    if p.suffix != ".npz":
        p = p.with_name(p.name + ".npz")
    with p.open("wb") as fh:
        payload: dict[str, Any] = dict(schedule.arrays)
        payload["header"] = np.array(json.dumps(schedule.header, sort_keys=True))
        np.savez(fh, **payload)
    return p


def load_schedule(path: str | Path, *, config_hash: str | None = None, rate_hz: float | None = None,
                  actuators: Sequence[str] | None = None,
                  sensors: Sequence[str] | None = None) -> GainSchedule:
    """Read and check a schedule; refuse (ConfigError) a damaged file or one made for something else.

    Parameters
    ----------
    config_hash
        The running model's ``config_hash``; a schedule designed for another configuration is refused.
    rate_hz, actuators, sensors
        What the controller node runs; refused if they differ from the schedule's.
    """
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"{p}: no such gain-schedule file")
    try:
        with np.load(p, allow_pickle=False) as z:
            header = json.loads(str(z["header"][()]))
            arrays = {k: np.asarray(z[k], dtype=float) for k in z.files if k != "header"}
    except (OSError, ValueError, KeyError) as exc:
        raise ConfigError(f"{p}: not a gain-schedule file ({exc})") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise ConfigError(f"{p}: not a gain-schedule file (format {header.get('format')!r})")
    if header.get("version") != VERSION:
        raise ConfigError(f"{p}: gain-schedule version {header.get('version')!r}, expected {VERSION}")
    if _digest(arrays) != header.get("arrays_sha256"):
        raise ConfigError(f"{p}: gain-schedule arrays do not match their digest (damaged file)")
    if config_hash is not None and header["config_hash"] != config_hash:
        raise ConfigError(f"{p}: schedule made for model {header['model']!r} with config hash "
                          f"{header['config_hash'][:12]}, the running model has {config_hash[:12]}; "
                          "redesign it")
    if rate_hz is not None and not math.isclose(float(header["rate_hz"]), float(rate_hz), rel_tol=1e-12):
        raise ConfigError(f"{p}: schedule designed for {header['rate_hz']:g} Hz, "
                          f"controller runs at {rate_hz:g} Hz")
    if actuators is not None and list(actuators) != header["actuators"]:
        raise ConfigError(f"{p}: schedule actuators {','.join(header['actuators'])}, "
                          f"controller expects {','.join(actuators)}")
    if sensors is not None:
        want = [s if s.startswith("laser_") or s in header["sensors"] else f"laser_{s}" for s in sensors]
        if want != header["sensors"]:
            raise ConfigError(f"{p}: schedule sensors {','.join(header['sensors'])}, "
                              f"controller expects {','.join(want)}")
    return GainSchedule(header=header, arrays=arrays)

