"""The session report figure: ten panels on one page, drawn with matplotlib's object API (Agg canvas).

:func:`build_figure` turns a :class:`~wingtunnel.report.data.SessionData` into a
:class:`matplotlib.figure.Figure` without touching pyplot's global state. Each panel's axes carries a
``gid`` (:data:`PANELS` keys) so tests and callers can find it; a panel whose topic is missing shows
"no data" instead of failing. The deploy instant is a red dashed line on every time axis.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from wingtunnel.report.data import SessionData

__all__ = ["NO_DATA", "PANELS", "build_figure", "panel", "tip_peaks_hz", "tip_psd", "tip_psds",
           "tip_response_peaks_hz"]

NO_DATA = "no data"

PANELS: dict[str, str] = {
    "airspeed": "Tunnel airspeed",
    "stopper": "Stopper",
    "tip_lasers": "Tip lasers (displacement)",
    "other_lasers": "Other lasers (displacement)",
    "piezo": "Piezo commands",
    "flap": "Flap command",
    "psd": "Tip response PSD",
    "spectrogram": "Tip response spectrogram",
    "jitter": "Loop period jitter (/diagnostics)",
    "latency": "Controller latency",
}
"""Panel key -> title prefix."""

DEPLOY_COLOR = "#d62728"
LIMIT_COLOR = "#b30000"
F_MAX_HZ = 100.0
MIN_PSD_SAMPLES = 128
PEAK_PROMINENCE_DECADES = 0.7
"""A PSD peak must stand this many decades above its surroundings ..."""
PEAK_RANGE_DECADES = 6.0
"""... and lie within this many decades of the highest PSD value."""


def panel(fig: Figure, key: str) -> Axes:
    """The axes of panel ``key`` in a figure made by :func:`build_figure`."""
    for ax in fig.axes:
        if ax.get_gid() == key:
            return ax
    raise KeyError(f"no panel {key!r}")


def _no_data(ax: Axes, why: str = "") -> None:
    ax.text(0.5, 0.5, NO_DATA + (f"\n({why})" if why else ""), transform=ax.transAxes, ha="center",
            va="center", fontsize=14, color="0.45")
    ax.set_xticks([])
    ax.set_yticks([])


def _time_axis(ax: Axes, data: SessionData) -> None:
    ax.set_xlabel("time [s]")
    if data.duration_s > 0:
        ax.set_xlim(0.0, data.duration_s)
    ax.grid(True, alpha=0.3)
    if data.deploy is not None:
        ax.axvline(data.deploy.t_s, color=DEPLOY_COLOR, ls="--", lw=1.3, label="stopper deploy")


def _legend(ax: Axes) -> None:
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper left", fontsize=9, framealpha=0.85)


def _sample_rate_hz(t_s: np.ndarray) -> float:
    if t_s.size < 2:
        return math.nan
    dt = float(np.median(np.diff(t_s)))
    return 1.0 / dt if dt > 0 else math.nan


def _laser_rate_hz(data: SessionData, sensor: str, t_s: np.ndarray) -> float:
    """The laser's sampling rate: from its header stamps (``laser_sample_rate_hz``), else from the log
    times ``t_s``, which come in bursts when a session ran late."""
    fs = data.laser_sample_rate_hz.get(sensor, math.nan)
    return fs if math.isfinite(fs) and fs > 0 else _sample_rate_hz(t_s)


def _psd_window(data: SessionData, sensor: str) -> tuple[np.ndarray, np.ndarray, str]:
    """Samples of ``sensor`` for the PSD: the stowed part before a deploy when long enough."""
    s = data.laser_displacement_m[sensor]
    t, y = s.t_s, s.values
    ok = np.isfinite(y)
    label = "whole session"
    win = data.in_statistics_window(sensor)
    if win is not None and int((ok & win).sum()) >= MIN_PSD_SAMPLES:
        # the session's statistics window, as its summary and the predicted (steady-state) PSD
        ok = ok & win
        label = f"from {float(t[int(np.argmax(win))]):.2f} s"
    t, y = t[ok], y[ok]
    if data.deploy is not None:
        before = t < data.deploy.t_s
        if int(before.sum()) >= MIN_PSD_SAMPLES:
            t, y = t[before], y[before]
            label = f"stowed, {float(t[0]):.2f}-{data.deploy.t_s:.2f} s"
    return t, y, label


def tip_psd(data: SessionData, sensor: str) -> tuple[np.ndarray, np.ndarray, str] | None:
    """Welch PSD [m^2/Hz] of ``sensor``'s displacement: ``(f_hz, psd, window label)`` or ``None``."""
    from scipy.signal import welch

    if sensor not in data.laser_displacement_m:
        return None
    t, y, label = _psd_window(data, sensor)
    fs = _laser_rate_hz(data, sensor, t)
    if y.size < MIN_PSD_SAMPLES or not math.isfinite(fs):
        return None
    # segments of ~0.5 s (the largest power of 2 below one second of samples), longer for a long record:
    # at least 8 of them (15 averages with the half overlap); a 1 kHz laser over 10 s gets 1024 (0.98 Hz
    # bins), over 55 s 4096 (0.24 Hz) instead of 512 (1.95 Hz)
    short = max(MIN_PSD_SAMPLES, 2 ** int(math.log2(max(fs, 1.0))))
    nperseg = int(min(y.size, max(short, 2 ** int(math.log2(max(y.size // 8, 1))))))
    f, p = welch(y - y.mean(), fs=fs, nperseg=nperseg, detrend="linear")
    return np.asarray(f), np.asarray(p), label


def tip_peaks_hz(f_hz: np.ndarray, psd: np.ndarray, n: int = 3) -> list[float]:
    """Frequencies of the ``n`` most prominent PSD peaks (log power) below :data:`F_MAX_HZ`, ascending."""
    from scipy.signal import find_peaks

    keep = (f_hz > 0) & (f_hz <= F_MAX_HZ) & (psd > 0)
    f, p = f_hz[keep], psd[keep]
    if f.size < 3:
        return []
    logp = np.log10(p)
    idx, props = find_peaks(logp, prominence=PEAK_PROMINENCE_DECADES)
    strong = logp[idx] >= logp.max() - PEAK_RANGE_DECADES
    idx, prom = idx[strong], props["prominences"][strong]
    if idx.size == 0:
        idx, order = np.array([int(np.argmax(p))]), np.array([0])
    else:
        order = np.argsort(prom)[::-1][:n]
    df = float(f[1] - f[0])
    digits = max(0, math.ceil(-math.log10(df / 10.0)))  # a tenth of a bin: what the interpolation resolves
    return sorted(round(_refined_peak_hz(f, logp, int(i)), digits) for i in idx[order])


def psd_resolution_hz(f_hz: np.ndarray) -> float | None:
    """Bin width of a PSD's frequency grid."""
    return float(f_hz[1] - f_hz[0]) if f_hz.size > 1 else None


def _refined_peak_hz(f: np.ndarray, logp: np.ndarray, i: int) -> float:
    """The peak at bin ``i`` between the bins, by a parabola through the log power of ``i`` and its two
    neighbours (a Welch bin is ~1-2 Hz wide: the bin centre alone was up to half a bin off)."""
    if i <= 0 or i >= f.size - 1:
        return float(f[i])
    a, b, c = float(logp[i - 1]), float(logp[i]), float(logp[i + 1])
    den = a - 2.0 * b + c
    d = 0.5 * (a - c) / den if den < 0 else 0.0
    return float(f[i] + max(-0.5, min(0.5, d)) * (f[i + 1] - f[i]))


def _summed(curves: list[tuple[str, tuple[np.ndarray, np.ndarray, str]]]) -> tuple[np.ndarray, np.ndarray]:
    """Sum of the PSDs on the first curve's frequency grid (the tip sensors share one sample clock)."""
    f0 = curves[0][1][0]
    total = np.zeros_like(f0)
    for _, (f, p, _) in curves:
        total += p if f.shape == f0.shape and np.allclose(f, f0) else np.interp(f0, f, p)
    return f0, total


def tip_psds(data: SessionData) -> list[tuple[str, tuple[np.ndarray, np.ndarray, str]]]:
    """PSD of every tip sensor that has enough samples."""
    out = []
    for s in _tip_sensors(data):
        c = tip_psd(data, s)
        if c is not None:
            out.append((s, c))
    return out


def tip_response_peaks_hz(data: SessionData) -> tuple[list[float], float | None]:
    """PSD peaks of the summed tip-sensor PSDs (what the PSD panel marks) and the PSD's bin width; empty and
    None without laser data."""
    curves = tip_psds(data)
    if not curves:
        return [], None
    f, p = _summed(curves)
    return tip_peaks_hz(f, p), psd_resolution_hz(f)


def _airspeed(ax: Axes, data: SessionData) -> None:
    a, r = data.airspeed_m_s, data.speed_request_m_s
    if not len(a) and not len(r):
        return _no_data(ax, "/tunnel/airspeed missing")
    if len(a):
        ax.plot(a.t_s, a.values, color="#1f77b4", lw=1.8, label="measured /tunnel/airspeed")
        ax.set_title(f"{PANELS['airspeed']}: {a.values.min():.1f}-{a.values.max():.1f} m/s")
    else:
        ax.set_title(PANELS["airspeed"])
    if len(r):
        ax.plot(r.t_s, r.values, "v", color="#ff7f0e", ms=9, label="speed request")
    ax.set_ylabel("airspeed [m/s]")
    _time_axis(ax, data)
    _legend(ax)


def _stopper(ax: Axes, data: SessionData) -> None:
    p, c = data.stopper_position, data.stopper_command
    title = PANELS["stopper"]
    if not len(p) and not len(c):
        ax.set_title(title)
        return _no_data(ax, "/stopper/state and /stopper/command missing")
    if len(p):
        ax.plot(p.t_s, p.values, color="#2ca02c", lw=2, label="mass position /stopper/state")
    if len(c):
        t = np.append(c.t_s, data.duration_s) if data.duration_s > c.t_s[-1] else c.t_s
        v = np.append(c.values, c.values[-1]) if t.size > c.t_s.size else c.values
        ax.step(t, v, where="post", color="0.3", ls=":", lw=1.5, label="deploy command")
    ax.set_ylim(-0.08, 1.25)
    ax.set_yticks([0, 0.5, 1])
    ax.set_ylabel("position [0 stowed .. 1 deployed]")
    _time_axis(ax, data)
    if data.deploy is not None:
        cause = data.deploy.cause or "cause not recorded"
        if data.deploy.sensor:
            cause += f" ({data.deploy.sensor})"
        title += f": deployed at {data.deploy.t_s:.3f} s, {cause}"
        late = data.duration_s > 0 and data.deploy.t_s > 0.6 * data.duration_s
        ax.annotate(f"deploy {data.deploy.t_s:.3f} s\n{cause}", xy=(data.deploy.t_s, 1.0),
                    xytext=(-6 if late else 6, -4), textcoords="offset points", va="top",
                    ha="right" if late else "left", color=DEPLOY_COLOR, fontsize=10)
    else:
        title += ": not deployed"
    ax.set_title(title)
    _legend(ax)


def _displacement_limit_m(data: SessionData) -> float | None:
    """The limit the recorded stopper applied (its parameters, else the safety default); None without them."""
    params = data.node_parameters.get("stopper")
    if not params:
        return None
    from wingtunnel.nodes.stopper import effective_displacement

    try:
        return effective_displacement(params)[0]
    except (TypeError, ValueError):
        return None


def _lasers(ax: Axes, data: SessionData, sensors: list[str], key: str) -> None:
    ax.set_title(PANELS[key])
    if not sensors:
        return _no_data(ax, "no /wing/laser/* topic" if key == "tip_lasers" else "no other laser topics")
    peak = 0.0
    for s in sensors:
        ser = data.laser_displacement_m[s]
        ax.plot(ser.t_s, ser.values * 1e3, lw=1.0, label=s)
        finite = ser.values[np.isfinite(ser.values)]
        if finite.size:
            peak = max(peak, float(np.abs(finite).max()))
    limit = _displacement_limit_m(data)
    if limit is not None:
        ax.axhline(limit * 1e3, color=LIMIT_COLOR, ls="--", lw=1, label=f"deploy limit ±{limit * 1e3:.0f} mm")
        ax.axhline(-limit * 1e3, color=LIMIT_COLOR, ls="--", lw=1)
    ax.set_title(f"{PANELS[key]}: peak {peak * 1e3:.2f} mm")
    ax.set_ylabel("displacement [mm]")
    _time_axis(ax, data)
    _legend(ax)


def _piezo(ax: Axes, data: SessionData) -> None:
    names = [n for n in data.commands if n.startswith("piezo")]
    lim = data.piezo_limit_v
    ax.set_title(f"{PANELS['piezo']} (limit ±{lim:.0f} V)")
    if not names:
        return _no_data(ax, "no piezo in /wing/command")
    for n in names:
        s = data.commands[n]
        (ln,) = ax.plot(s.t_s, s.values, lw=1.0, label=f"{n} command")
        applied = data.actuators.get(n)
        if applied is not None and len(applied):
            ax.plot(applied.t_s, applied.values, lw=0.8, ls="--", color=ln.get_color(), alpha=0.6,
                    label=f"{n} applied")
    ax.axhline(lim, color=LIMIT_COLOR, ls="--", lw=1.2, label=f"limit ±{lim:.0f} V")
    ax.axhline(-lim, color=LIMIT_COLOR, ls="--", lw=1.2)
    ax.set_ylim(-1.15 * lim, 1.15 * lim)
    ax.set_ylabel("voltage [V]")
    _time_axis(ax, data)
    _legend(ax)


def _flap(ax: Axes, data: SessionData) -> None:
    lim_deg = math.degrees(data.flap_limit_rad)
    ax.set_title(f"{PANELS['flap']} (limit ±{lim_deg:.1f} deg)")
    if "flap" not in data.commands:
        return _no_data(ax, "flap not commanded in /wing/command")
    s = data.commands["flap"]
    ax.plot(s.t_s, np.degrees(s.values), color="#9467bd", lw=1.0, label="flap command")
    applied = data.actuators.get("flap")
    if applied is not None and len(applied):
        ax.plot(applied.t_s, np.degrees(applied.values), color="#9467bd", lw=0.8, ls="--", alpha=0.6,
                label="flap applied")
    ax.axhline(lim_deg, color=LIMIT_COLOR, ls="--", lw=1.2, label=f"limit ±{lim_deg:.1f} deg")
    ax.axhline(-lim_deg, color=LIMIT_COLOR, ls="--", lw=1.2)
    ax.set_ylim(-1.15 * lim_deg, 1.15 * lim_deg)
    ax.set_ylabel("flap angle [deg]")
    _time_axis(ax, data)
    _legend(ax)


def _tip_sensors(data: SessionData) -> list[str]:
    tips = [s for s in data.sensors if s.startswith("tip")]
    return tips or data.sensors[:2]


def _mark_model_modes(ax: Axes, data: SessionData) -> None:
    from wingtunnel.report.modes import model_modes

    found = model_modes(data, F_MAX_HZ)
    if found is None:
        return
    name, airspeed, modes = found
    for i, m in enumerate(modes):
        ax.plot([m.frequency_hz], [0.97], "v", transform=ax.get_xaxis_transform(), ms=9,
                color=DEPLOY_COLOR if m.damping < 0 else "0.25", clip_on=False,
                label=f"{name} modes at {airspeed:.1f} m/s (red: unstable)" if i == 0 else "_nolegend_")
        ax.annotate(f"{m.frequency_hz:.1f}", xy=(m.frequency_hz, 0.97), xycoords=ax.get_xaxis_transform(),
                    xytext=(0, -12), textcoords="offset points", ha="center", va="top", fontsize=8,
                    color="0.25")


def _predicted_overlay(ax: Axes, data: SessionData,
                       curves: list[tuple[str, tuple[np.ndarray, np.ndarray, str]]]) -> None:
    """The predicted open (grey) and closed loop (dashed, the sensor's colour) PSDs over the measured."""
    from wingtunnel.report.prediction import predicted_tip_psds

    f = np.linspace(0.25, F_MAX_HZ, 600)
    pred, why = predicted_tip_psds(data, [s for s, _ in curves], f)
    if why is not None:
        ax.text(0.99, 0.02, f"no prediction: {why}", transform=ax.transAxes, ha="right", va="bottom",
                fontsize=8, color="0.35")
        return
    colors = {ln.get_label(): ln.get_color() for ln in ax.get_lines()}
    for s, row in pred.items():
        po, pc = row.get("open_loop"), row.get("closed_loop")
        if po is not None:
            ax.semilogy(f, po * 1e6, color="0.55", lw=1.0, ls="--", label=f"{s} predicted, open loop")
        if pc is not None:
            ax.semilogy(f, pc * 1e6, color=colors.get(s, "k"), lw=1.3, ls="--",
                        label=f"{s} predicted, closed loop")


def _psd(ax: Axes, data: SessionData, model_marks: bool = True) -> None:
    ax.set_title(PANELS["psd"])
    curves = tip_psds(data)
    if not curves:
        return _no_data(ax, "no laser data long enough for a PSD")
    label = curves[0][1][2]
    for s, (f, p, _) in curves:
        keep = (f > 0) & (f <= F_MAX_HZ)
        ax.semilogy(f[keep], p[keep] * 1e6, lw=1.2, label=s)  # m^2/Hz -> mm^2/Hz
    if model_marks:
        _predicted_overlay(ax, data, curves)
    f0, p0 = _summed(curves)
    peaks = tip_peaks_hz(f0, p0)
    for fp in peaks:
        ax.axvline(fp, color="0.4", ls=":", lw=1)
        y = max(float(np.interp(fp, f, p)) for _, (f, p, _) in curves) * 1e6
        ax.annotate(f"{fp:.1f} Hz", xy=(fp, y), xytext=(4, 4), textcoords="offset points", va="bottom",
                    fontsize=11, color="0.1", fontweight="bold")
    if model_marks:
        _mark_model_modes(ax, data)
    res = psd_resolution_hz(f0)
    bins = "" if res is None else f"; bins {res:.2g} Hz"
    ax.set_title(f"{PANELS['psd']} ({label}{bins}); peaks " + ", ".join(f"{fp:.1f}" for fp in peaks) + " Hz")
    ax.set_xlim(0.0, F_MAX_HZ)
    lo, hi = ax.get_ylim()
    ax.set_ylim(lo, hi * 300.0)  # headroom: peak labels under the model-mode marks
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("PSD [mm²/Hz]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="lower left", fontsize=7, ncol=2, framealpha=0.85)


def _spectrogram(ax: Axes, data: SessionData) -> None:
    from scipy.signal import spectrogram

    tips = _tip_sensors(data)
    ax.set_title(PANELS["spectrogram"])
    if not tips:
        return _no_data(ax, "no laser data")
    s = data.laser_displacement_m[tips[0]]
    ok = np.isfinite(s.values)
    t, y = s.t_s[ok], s.values[ok]
    fs = _laser_rate_hz(data, tips[0], t)
    if y.size < 2 * MIN_PSD_SAMPLES or not math.isfinite(fs):
        return _no_data(ax, f"{tips[0]}: too few samples")
    nperseg = int(min(max(MIN_PSD_SAMPLES, 2 ** int(math.log2(max(fs / 2, 1.0)))), y.size // 4))
    f, tt, sxx = spectrogram(y - y.mean(), fs=fs, nperseg=nperseg, noverlap=nperseg * 7 // 8)
    keep = f <= F_MAX_HZ
    power = 10 * np.log10(np.maximum(sxx[keep] * 1e6, 1e-30))
    vmax = float(power.max())
    mesh = ax.pcolormesh(tt + t[0], f[keep], power, shading="auto", cmap="viridis", vmin=vmax - 60, vmax=vmax)
    fig = ax.get_figure()
    if isinstance(fig, Figure):
        cax = ax.inset_axes((1.01, 0.0, 0.025, 1.0))
        fig.colorbar(mesh, cax=cax, label="PSD [dB re 1 mm²/Hz]")
    ax.set_title(f"{PANELS['spectrogram']} ({tips[0]})")
    ax.set_ylabel("frequency [Hz]")
    ax.set_ylim(0.0, F_MAX_HZ)
    _time_axis(ax, data)
    ax.grid(False)
    _legend(ax)


def _loop_plot(ax: Axes, data: SessionData, keys: tuple[str, ...], key: str, extra: Any = None) -> bool:
    drawn = False
    for node in sorted(data.loops):
        loop = data.loops[node]
        for k in keys:
            v = loop.values_us.get(k)
            if v is None or not np.isfinite(v).any():
                continue
            name = k.removesuffix("_us").replace("_", " ")
            ax.plot(loop.t_s, v, "o-", ms=4, lw=1.2, label=f"{node} {name}")
            drawn = True
    return drawn


def _wide_range_scale(ax: Axes, linear_below_us: float = 100.0) -> None:
    """Symmetric-log y axis when the values span more than ~2 decades above ``linear_below_us``.

    Loop timing has rare outliers (a 50 ms stall) next to a typical 100 us; a linear axis hides the typical.
    """
    top = 0.0
    for ln in ax.get_lines():
        y = np.asarray(ln.get_ydata(), dtype=float)
        if y.size and np.isfinite(y).any():
            top = max(top, float(np.nanmax(np.abs(y))))
    if top > 100.0 * linear_below_us:
        ax.set_yscale("symlog", linthresh=linear_below_us)
        ax.set_ylim(bottom=0.0)
        ax.set_ylabel(ax.get_ylabel() + " (log above 100)")


def _jitter(ax: Axes, data: SessionData) -> None:
    backend = str(data.session_info.get("backend", data.session_info.get("wingtunnel_backend", "")))
    ax.set_title(PANELS["jitter"] + (f", backend {backend}" if backend else ""))
    if not _loop_plot(ax, data, ("jitter_p99_us", "jitter_max_us"), "jitter"):
        return _no_data(ax, "no loop timing in /diagnostics")
    if backend == "inproc":
        ax.text(0.99, 0.95, "inproc runs on simulated time: jitter 0 by construction", transform=ax.transAxes,
                ha="right", va="top", fontsize=9, color="0.35")
    ax.set_ylabel("period jitter [µs]")
    _wide_range_scale(ax)
    _time_axis(ax, data)
    _legend(ax)


def _latency(ax: Axes, data: SessionData) -> None:
    ax.set_title(PANELS["latency"] + " (command receive - sample stamp)")
    drawn = _loop_plot(ax, data, ("latency_p99_us", "latency_max_us", "command_latency_p99_us"), "latency")
    lat = data.command_latency_s
    if len(lat):
        ax.plot(lat.t_s, lat.values * 1e6, color="0.6", lw=0.6, alpha=0.8,
                label="per /wing/command (bag log time - stamp)")
        drawn = True
    if not drawn:
        return _no_data(ax, "no latency in /diagnostics or /wing/command")
    ax.set_ylabel("latency [µs]")
    _wide_range_scale(ax)
    _time_axis(ax, data)
    _legend(ax)


def _suptitle(data: SessionData) -> str:
    plant = data.node_parameters.get("plant_sim", {})
    ctrl = data.node_parameters.get("controller", {})
    parts = [f"wingtunnel session {data.bag.name}"]
    if plant.get("model"):
        parts.append(f"model {plant['model']}")
    backend = data.session_info.get("backend") or data.session_info.get("wingtunnel_backend")
    if backend:
        parts.append(f"backend {backend}")
    if ctrl.get("mode"):
        parts.append(f"controller {ctrl['mode']}")
    parts.append(f"{data.duration_s:.2f} s")
    line2 = (f"STOPPER DEPLOYED at {data.deploy.t_s:.3f} s, cause {data.deploy.cause or 'not recorded'}"
             if data.deploy is not None else "stopper not deployed")
    return " | ".join(parts) + "\n" + line2


def build_figure(data: SessionData, *, model_marks: bool = True) -> Figure:
    """The report figure of ``data`` (5 x 2 panels, 16 x 22 in at 100 dpi).

    ``model_marks``: mark the bag's model modes at the session airspeed on the PSD (loads the model).
    """
    fig = Figure(figsize=(16, 22), dpi=100, layout="constrained")
    axes = fig.subplots(5, 2)
    keys = list(PANELS)
    for ax, key in zip(axes.flat, keys, strict=True):
        ax.set_gid(key)
    tips = _tip_sensors(data)
    others = [s for s in data.sensors if s not in tips]
    _airspeed(panel(fig, "airspeed"), data)
    _stopper(panel(fig, "stopper"), data)
    _lasers(panel(fig, "tip_lasers"), data, tips, "tip_lasers")
    _lasers(panel(fig, "other_lasers"), data, others, "other_lasers")
    _piezo(panel(fig, "piezo"), data)
    _flap(panel(fig, "flap"), data)
    _psd(panel(fig, "psd"), data, model_marks)
    _spectrogram(panel(fig, "spectrogram"), data)
    _jitter(panel(fig, "jitter"), data)
    _latency(panel(fig, "latency"), data)
    fig.suptitle(_suptitle(data), fontsize=14, fontweight="bold")
    return fig
