"""The session report: panels, units and plotted data checked against the bag read independently (rosbags).

The reference bags (tests/data) are real inproc sessions; ``controller_failure`` has a controller kill at
1 s and a controller-watchdog deploy. Every expected number here comes from rosbags' AnyReader and numpy, not
from wingtunnel.report.
"""

from __future__ import annotations

import base64
import json
import math
import re
import subprocess
import sys
from pathlib import Path

import matplotlib
import numpy as np
import pytest
import yaml
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

matplotlib.use("Agg")

from wingtunnel.report import write_report
from wingtunnel.report.data import load_session
from wingtunnel.report.figure import NO_DATA, PANELS, build_figure, panel

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "tests" / "data"
FAILURE = DATA / "controller_failure"
FLUTTER = DATA / "flutter_onset_controller_off"
WINGTUNNEL = [sys.executable, "-m", "wingtunnel"]

pytestmark = pytest.mark.skipif(not FAILURE.exists(), reason="reference bags (tests/data) not present")


def read_bag(bag: Path) -> dict[str, list[tuple[int, object]]]:
    """topic -> [(log_time_ns, msg)] with rosbags, and the bag start time under key ''."""
    out: dict[str, list[tuple[int, object]]] = {}
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
        for conn, t, raw in r.messages():
            out.setdefault(conn.topic, []).append((t, r.deserialize(raw, conn.msgtype)))
        out[""] = [(r.start_time, None), (r.end_time, None)]
    return out


def custom_params(bag: Path, node: str) -> dict:
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    return json.loads(meta["custom_data"][f"wingtunnel_node_parameters.{node}"])


def plant_limits(bag: Path) -> dict[str, float]:
    """Actuator limits the plant applied: plant_sim.actuator_specs (its parameters, else the model's)."""
    from wingtunnel.model.registry import load_model
    from wingtunnel.nodes.plant_sim import actuator_specs

    plant = custom_params(bag, "plant_sim")
    model = load_model(plant["model"], plant["model_overrides"])
    p = dict(plant)
    for key in ("piezo_slew_v_s", "flap_rate_rad_s", "piezo_limit_v", "flap_limit_rad"):
        p.setdefault(key, None)
    specs = {s.name: s.limit for s in actuator_specs(model.state_space(0.0), p)}
    if "flap" not in specs:  # a piezo-only model: the plant has no flap channel; the table's 1 deg is shown
        from wingtunnel.control.weights import ACTUATOR_MAXIMA

        specs["flap"] = ACTUATOR_MAXIMA["flap"]
    return specs


def deploy_t_s(bag: dict) -> float:
    t0 = bag[""][0][0]
    return (min(t for t, m in bag["/stopper/command"] if m.position[0] >= 0.5) - t0) * 1e-9


def line(ax, label: str):
    for ln in ax.get_lines():
        if ln.get_label() == label:
            return ln
    raise AssertionError(f"no line {label!r} in {[ln.get_label() for ln in ax.get_lines()]}")


def texts(ax) -> str:
    return " ".join(t.get_text() for t in ax.texts)


@pytest.fixture(scope="module")
def failure() -> tuple[dict, object]:
    bag = read_bag(FAILURE)
    fig = build_figure(load_session(FAILURE))
    return bag, fig


def test_all_panels_present_with_units(failure):
    _, fig = failure
    gids = {ax.get_gid() for ax in fig.axes if ax.get_gid()}
    assert gids == set(PANELS)
    units = {"airspeed": "[m/s]", "tip_lasers": "[mm]", "other_lasers": "[mm]", "piezo": "[V]",
             "psd": "[mm²/Hz]", "spectrogram": "[Hz]", "jitter": "[µs]", "latency": "[µs]",
             "stopper": "deployed"}
    for key, unit in units.items():
        ax = panel(fig, key)
        assert ax.get_title().startswith(PANELS[key])
        assert unit in ax.get_ylabel(), (key, ax.get_ylabel())
        xl = ax.get_xlabel()
        assert xl == ("frequency [Hz]" if key == "psd" else "time [s]"), (key, xl)
    # this session commands only the piezos: the flap panel says so instead of failing
    assert NO_DATA in texts(panel(fig, "flap"))


def test_laser_and_airspeed_lines_are_the_bag_values(failure):
    bag, fig = failure
    t0 = bag[""][0][0]
    ax = panel(fig, "tip_lasers")
    for sensor in ("tip_le", "tip_te"):
        rows = bag[f"/wing/laser/{sensor}"]
        t = np.array([(lt - t0) * 1e-9 for lt, _ in rows])
        y = np.array([(m.range - 0.5 * (m.min_range + m.max_range)) * 1e3 for _, m in rows])
        ln = line(ax, sensor)
        np.testing.assert_allclose(ln.get_xdata(), t, atol=1e-12)
        np.testing.assert_allclose(ln.get_ydata(), y, rtol=1e-12, atol=1e-12)
    # the bag's stopper parameters say null: the safety schema's default applies
    from wingtunnel.safety.schema import validate_safety_config

    recorded = custom_params(FAILURE, "stopper")["displacement_limit_m"]
    limit_mm = (recorded or validate_safety_config({})["displacement"]["limit_m"]) * 1e3
    assert any(np.allclose(ln.get_ydata(), limit_mm) for ln in ax.get_lines())
    assert ax.get_xlim() == pytest.approx((0.0, (bag[""][1][0] - t0) * 1e-9))
    air = bag["/tunnel/airspeed"]
    ln = line(panel(fig, "airspeed"), "measured /tunnel/airspeed")
    np.testing.assert_allclose(ln.get_ydata(), [m.twist.linear.x for _, m in air])
    assert f"{min(m.twist.linear.x for _, m in air):.1f}" in panel(fig, "airspeed").get_title()


def test_commands_against_limits_from_the_bag_parameters(failure):
    bag, fig = failure
    ax = panel(fig, "piezo")
    limits = plant_limits(FAILURE)
    lim = limits["piezo_inboard"]
    assert f"±{lim:.0f} V" in ax.get_title()
    flat = [ln for ln in ax.get_lines() if np.allclose(ln.get_ydata(), ln.get_ydata()[0])]
    assert sorted(float(ln.get_ydata()[0]) for ln in flat) == [-lim, lim]
    cmds = bag["/wing/command"]
    names = list(cmds[0][1].name)
    for i, n in enumerate(names):
        np.testing.assert_allclose(line(ax, f"{n} command").get_ydata(), [m.position[i] for _, m in cmds])
    # the controller was killed at 1 s: its last command is before 1.1 s
    assert line(ax, f"{names[0]} command").get_xdata()[-1] < 1.1
    assert f"±{math.degrees(limits['flap']):.1f} deg" in panel(fig, "flap").get_title()


def test_deploy_instant_and_cause_marked(failure):
    bag, fig = failure
    t0 = bag[""][0][0]
    deploy_ns = min(t for t, m in bag["/stopper/command"] if m.position[0] >= 0.5)
    causes = {kv.value for _, m in bag["/safety/state"] for st in m.status for kv in st.values
              if kv.key == "cause"}
    causes.discard("")
    cause = json.loads((DATA / "controller_failure.expected.json").read_text())["deploy_events"][0]["cause"]
    assert causes == {cause} == {"controller_timeout"}
    expected = json.loads((DATA / "controller_failure.expected.json").read_text())["stopper_summary"]
    assert deploy_ns == expected["deploy_t_ns"]
    t_dep = (deploy_ns - t0) * 1e-9
    for key in ("airspeed", "stopper", "tip_lasers", "piezo", "jitter", "latency", "spectrogram"):
        ax = panel(fig, key)
        vlines = [ln for ln in ax.get_lines() if ln.get_label() == "stopper deploy"]
        assert len(vlines) == 1, key
        assert vlines[0].get_xdata()[0] == pytest.approx(t_dep)
    title = panel(fig, "stopper").get_title()
    assert f"{t_dep:.3f} s" in title and cause in title
    pos = bag["/stopper/state"]
    np.testing.assert_allclose(line(panel(fig, "stopper"), "mass position /stopper/state").get_ydata(),
                               [m.position[0] for _, m in pos])


def test_psd_peak_is_the_dominant_tip_frequency():
    """The flutter mode of the controller-off session, against a zero-padded numpy FFT of the stowed part."""
    bag = read_bag(FLUTTER)
    t0 = bag[""][0][0]
    deploy_ns = min(t for t, m in bag["/stopper/command"] if m.position[0] >= 0.5)
    rows = [(t, m) for t, m in bag["/wing/laser/tip_te"] if t < deploy_ns]
    y = np.array([m.range for _, m in rows])
    dt = np.median(np.diff([t for t, _ in rows])) * 1e-9
    y = (y - y.mean()) * np.hanning(y.size)
    spec = np.abs(np.fft.rfft(y, n=16 * y.size))
    f = np.fft.rfftfreq(16 * y.size, dt)
    f_peak = f[np.argmax(spec)]
    fig = build_figure(load_session(FLUTTER))
    ax = panel(fig, "psd")
    peaks = [float(v) for v in re.findall(r"([0-9.]+)(?:,| Hz)", ax.get_title().split("peaks", 1)[1])]
    assert peaks, ax.get_title()
    # the PSD cannot resolve better than 1/T, nor than its Welch bin (segments of the largest power of 2
    # samples below one second: ~0.5 s, 1.95 Hz at 1 kHz)
    fs = 1.0 / dt
    resolution_hz = max(1.0 / ((deploy_ns - t0) * 1e-9), fs / 2 ** math.floor(math.log2(fs)))
    assert min(abs(p - f_peak) for p in peaks) <= resolution_hz, (peaks, f_peak)
    assert "stowed" in ax.get_title()


def test_psd_of_a_late_session_uses_the_lasers_sample_rate_not_their_arrivals():
    """A session that ran late has log times in bursts: the plant published the samples it owed in one tick,
    the recorder took them together. The PSD used the median log-time step as its sampling rate (seen on a
    busy machine: 1091 Hz for a 1 kHz laser), so every frequency it reported was off by that factor. It now
    uses the rate of the lasers' header stamps. Here a 37 Hz sine sampled at 1 kHz arrives in threes, 0.1 ms
    apart, every 3 ms (median log step 0.1 ms); its PSD peak must be at 37 Hz."""
    from wingtunnel.report.data import Series, SessionData
    from wingtunnel.report.figure import tip_psd

    fs, f0, n = 1000.0, 37.0, 8192
    y = 1e-3 * np.sin(2 * np.pi * f0 * np.arange(n) / fs)
    t_log = np.arange(n) // 3 * 3e-3 + np.arange(n) % 3 * 1e-4  # arrivals: three samples per 3 ms, bunched
    data = SessionData(bag=Path("late"), laser_displacement_m={"tip_le": Series(t_log, y)},
                       laser_sample_rate_hz={"tip_le": fs})
    psd = tip_psd(data, "tip_le")
    assert psd is not None
    f, p, _ = psd
    df = float(f[1] - f[0])
    assert abs(float(f[np.argmax(p)]) - f0) <= df, (float(f[np.argmax(p)]), df)
    assert float(f[-1]) == pytest.approx(fs / 2)


def test_psd_peaks_lie_between_the_bins_and_the_resolution_is_stated():
    """The peaks were the Welch bin centres (0.5 s segments: 1.95 Hz bins at 1 kHz) printed to 7 digits: the
    wing's mode 1 came out 0.26 Hz (4.6 %) high (review). A 10 s record now gets 1 s segments and each peak
    is interpolated between its bins; the summary states the bin width. Here a 37.3 Hz sine between two
    bins, with white noise: closed form 37.3 Hz."""
    from wingtunnel.report.data import Series, SessionData
    from wingtunnel.report.figure import tip_response_peaks_hz

    fs, f0, n = 1000.0, 37.3, 10_000
    rng = np.random.default_rng(3)
    y = 1e-3 * np.sin(2 * np.pi * f0 * np.arange(n) / fs) + 1e-5 * rng.standard_normal(n)
    t = np.arange(n) / fs
    data = SessionData(bag=Path("sine"), laser_displacement_m={"tip_le": Series(t, y)},
                       laser_sample_rate_hz={"tip_le": fs})
    peaks, res = tip_response_peaks_hz(data)
    assert res == pytest.approx(fs / 1024)
    assert len(peaks) == 1 and abs(peaks[0] - f0) <= 0.1 * res, (peaks, res)
    assert peaks[0] == round(peaks[0], 2)  # a tenth of a bin, not 7 digits


def test_loop_timing_points_are_the_diagnostics_values(failure):
    bag, fig = failure
    t0 = bag[""][0][0]
    pts: dict[str, list[tuple[float, float]]] = {}
    for t, m in bag["/diagnostics"]:
        for st in m.status:
            kv = {k.key: k.value for k in st.values}
            if "jitter_p99_us" in kv:
                pts.setdefault(st.hardware_id, []).append(((t - t0) * 1e-9, float(kv["jitter_p99_us"])))
    ax = panel(fig, "jitter")
    assert set(pts) == {"plant_sim", "controller", "stopper"}
    for node, p in pts.items():
        ln = line(ax, f"{node} jitter p99")
        np.testing.assert_allclose(ln.get_xdata(), [a for a, _ in p])
        np.testing.assert_allclose(ln.get_ydata(), [b for _, b in p])
    lat = line(panel(fig, "latency"), "per /wing/command (bag log time - stamp)")
    cmds = bag["/wing/command"]
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for _, m in cmds]
    expected_us = [(t - s) * 1e-3 for (t, _), s in zip(cmds, stamps, strict=True)]
    np.testing.assert_allclose(lat.get_ydata(), expected_us)


def test_write_report_png_and_html(tmp_path):
    res = write_report(FAILURE, tmp_path / "out")
    png = res.png.read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    w, h = int.from_bytes(png[16:20], "big"), int.from_bytes(png[20:24], "big")
    assert (w, h) == (1600, 2200)
    page = res.html.read_text()
    m = re.search(r"data:image/png;base64,([A-Za-z0-9+/=]+)", page)
    assert m and base64.b64decode(m.group(1)) == png
    plant = custom_params(FAILURE, "plant_sim")
    assert "piezo_limit_v" in page and f"<td>dt_ns</td><td>{plant['dt_ns']}</td>" in page
    bag = read_bag(FAILURE)
    assert "controller_timeout" in page and f"{deploy_t_s(bag):.3f} s" in page
    assert res.summary["stopper_deployed"] is True and res.summary["stopper_cause"] == "controller_timeout"
    peak = max(abs(m.range - 0.5 * (m.min_range + m.max_range)) for _, m in bag["/wing/laser/tip_te"])
    assert res.summary["max_abs_displacement_tip_te_m"] == pytest.approx(peak)


def test_missing_topics_give_no_data_panels(tmp_path):
    from wingtunnel.bags import BagWriter
    from wingtunnel.msgs.typestore import msg_class

    Twist, Vector3 = msg_class("geometry_msgs/msg/TwistStamped"), msg_class("geometry_msgs/msg/Vector3")
    Header, Time = msg_class("std_msgs/msg/Header"), msg_class("builtin_interfaces/msg/Time")
    Tw = msg_class("geometry_msgs/msg/Twist")
    bag = tmp_path / "only_airspeed"
    with BagWriter(bag) as w:
        w.add_topic("/tunnel/airspeed", "geometry_msgs/msg/TwistStamped")
        for i in range(20):
            t = i * 10_000_000
            msg = Twist(Header(Time(0, t), "tunnel"), Tw(Vector3(30.0 + i, 0.0, 0.0), Vector3(0.0, 0.0, 0.0)))
            w.write("/tunnel/airspeed", msg, t, typename="geometry_msgs/msg/TwistStamped")
    res = write_report(bag, tmp_path / "out")
    assert res.png.exists() and res.html.exists()
    fig = build_figure(load_session(bag))
    for key in ("stopper", "tip_lasers", "other_lasers", "piezo", "flap", "psd", "spectrogram", "jitter",
                "latency"):
        assert NO_DATA in texts(panel(fig, key)), key
    np.testing.assert_allclose(line(panel(fig, "airspeed"), "measured /tunnel/airspeed").get_ydata(),
                               30.0 + np.arange(20))
    assert res.summary["stopper_deployed"] is False


@pytest.mark.parametrize("kind", ["missing", "text_file", "empty_dir"])
def test_cli_one_line_error_for_a_non_bag(tmp_path, kind):
    path = tmp_path / "x"
    if kind == "text_file":
        path.write_text("not a bag\n")
    elif kind == "empty_dir":
        path.mkdir()
    p = subprocess.run([*WINGTUNNEL, "report", str(path)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2
    assert "Traceback" not in p.stderr
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("wingtunnel report: error: ") and str(path) in lines[0]


def test_cli_json_contract(tmp_path):
    cmd = [*WINGTUNNEL, "report", str(FLUTTER), "--out", str(tmp_path), "--json", "--no-model-modes"]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert Path(out["png"]).exists() and Path(out["html"]).exists()
    assert out["summary"]["stopper_deploy_t_s"] == pytest.approx(deploy_t_s(read_bag(FLUTTER)))


def test_model_modes_marked_on_the_psd(failure):
    """Marks at the bag's model eigenfrequencies (registry model, stowed, median airspeed before deploy)."""
    from wingtunnel.model.registry import load_model

    bag, fig = failure
    plant = custom_params(FAILURE, "plant_sim")
    deploy_ns = min(t for t, m in bag["/stopper/command"] if m.position[0] >= 0.5)
    u = float(np.median([m.twist.linear.x for t, m in bag["/tunnel/airspeed"] if t < deploy_ns]))
    poles = np.linalg.eigvals(load_model(plant["model"], plant["model_overrides"]).state_space(
        u, stopper_position=0.0).A)
    f = poles.imag / (2 * np.pi)
    zeta = -poles.real / np.abs(poles)
    expected = sorted(f[(f > 0) & (f <= 100.0) & (zeta < 0.5)])
    ax = panel(fig, "psd")
    marks = sorted(float(ln.get_xdata()[0]) for ln in ax.get_lines() if ln.get_marker() == "v")
    np.testing.assert_allclose(marks, expected)
    assert any(f"modes at {u:.1f} m/s" in str(ln.get_label()) for ln in ax.get_lines())


@pytest.fixture(scope="module")
def flap_session(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A fresh 2 s inproc session commanding both piezos and the flap (wingtunnel session)."""
    bag = tmp_path_factory.mktemp("flap") / "bag"
    cmd = [*WINGTUNNEL, "session", "--backend", "inproc", "--duration-s", "2", "--actuators",
           "piezo_inboard,piezo_outboard,flap", "--bag", str(bag), "--json"]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    if p.returncode != 0:
        pytest.skip(f"wingtunnel session --backend inproc failed: {p.stderr.strip()[-300:]}")
    return bag


def test_report_of_a_fresh_session_with_flap(flap_session, tmp_path):
    bag = read_bag(flap_session)
    res = write_report(flap_session, tmp_path)
    assert res.png.exists()
    fig = build_figure(load_session(flap_session), model_marks=False)
    cmds = bag["/wing/command"]
    names = list(cmds[0][1].name)
    assert names == ["piezo_inboard", "piezo_outboard", "flap"]
    ax = panel(fig, "flap")
    flap_deg = [math.degrees(m.position[2]) for _, m in cmds]
    np.testing.assert_allclose(line(ax, "flap command").get_ydata(), flap_deg)
    applied = bag["/wing/actuators"]
    np.testing.assert_allclose(line(ax, "flap applied").get_ydata(),
                               [math.degrees(m.position[list(m.name).index("flap")]) for _, m in applied])
    lim = math.degrees(plant_limits(flap_session)["flap"])
    assert max(abs(math.degrees(m.position[2])) for _, m in applied) <= lim + 1e-9
    assert sorted(float(ln.get_ydata()[0]) for ln in ax.get_lines() if "limit" in str(ln.get_label())
                  or ln.get_label().startswith("_")) == pytest.approx([-lim, lim])
    assert NO_DATA not in texts(ax) and ax.get_ylabel() == "flap angle [deg]"
    assert res.summary["max_abs_command_flap_rad"] == pytest.approx(max(abs(m.position[2]) for _, m in cmds))
