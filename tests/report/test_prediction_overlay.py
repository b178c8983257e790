"""Issue 14: the report's PSD panel overlays the predicted open- and closed-loop tip PSDs, from the bag alone.

The overlay is computed from the recorded node parameters and the gain schedule the session copied into the
bag directory; its integral must equal the session summary's own predicted RMS (one measure, two readers).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from wingtunnel.report.data import load_session
from wingtunnel.report.figure import build_figure
from wingtunnel.report.prediction import SCHEDULE_FILE, predicted_tip_psds

WINGTUNNEL = [sys.executable, "-m", "wingtunnel"]


@pytest.fixture(scope="module")
def session(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    bag = tmp_path_factory.mktemp("sup") / "bag"
    cmd = [*WINGTUNNEL, "session", "--backend", "inproc", "--duration-s", "12", "--airspeed-m-s", "48",
           "--bag", str(bag), "--json"]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=True)
    return bag, json.loads(p.stdout)


def test_overlay_integrates_to_the_summary_prediction(session) -> None:
    bag, summary = session
    assert (bag / SCHEDULE_FILE).is_file()
    data = load_session(bag)
    f = np.linspace(0.0, 500.0, 5001)
    pred, why = predicted_tip_psds(data, ["tip_le", "tip_te"], f)
    assert why is None
    sup = summary["suppression"]
    for s in ("tip_le", "tip_te"):
        for loop in ("open_loop", "closed_loop"):
            S = pred[s][loop]
            assert S is not None
            rms = math.sqrt(float(np.sum(0.5 * (S[1:] + S[:-1]) * np.diff(f))))
            assert rms == pytest.approx(sup["laser_rms_m"][s][f"predicted_{loop}"], rel=5e-3)


def test_psd_panel_draws_measured_and_predicted(session) -> None:
    bag, _ = session
    fig = build_figure(load_session(bag), model_marks=True)
    ax = next(a for a in fig.axes if a.get_title().startswith("Tip response PSD"))
    labels = [str(ln.get_label()) for ln in ax.get_lines()]
    for s in ("tip_le", "tip_te"):
        assert s in labels
        assert f"{s} predicted, open loop" in labels and f"{s} predicted, closed loop" in labels


def test_no_schedule_no_overlay_and_the_reason(session, tmp_path) -> None:
    import shutil

    bag, _ = session
    copy = tmp_path / "bag"
    shutil.copytree(bag, copy)
    (copy / SCHEDULE_FILE).unlink()
    pred, why = predicted_tip_psds(load_session(copy), ["tip_le"], np.linspace(1, 100, 10))
    assert pred == {} and why is not None and SCHEDULE_FILE in why


def test_a_moved_model_file_gives_a_report_without_prediction_and_the_reason(tmp_path) -> None:
    """A session on a model YAML file that has since moved: `wingtunnel report` failed entirely (one-line
    error, exit 2) because the prediction loaded the model unguarded, while the mode marks already did
    without it (review). The report is written; the PSD panel says the model could not be loaded."""
    from wingtunnel.model.registry import BUILTIN_DIR

    model = tmp_path / "mywing.yaml"
    model.write_text((BUILTIN_DIR / "wing-baseline.yaml").read_text())
    session = tmp_path / "session.yaml"
    session.write_text(f"model: {model}\n")
    bag = tmp_path / "bag"
    cmd = [*WINGTUNNEL, "session", str(session), "--backend", "inproc", "--controller", "off", "--duration-s",
           "1", "--airspeed-m-s", "40", "--bag", str(bag)]
    subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=True)
    model.rename(tmp_path / "mywing.yaml.moved")
    p = subprocess.run([*WINGTUNNEL, "report", str(bag), "--out", str(tmp_path / "out"), "--json"],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert Path(out["png"]).is_file() and Path(out["html"]).is_file()
    pred, why = predicted_tip_psds(load_session(bag), ["tip_le"], np.linspace(1, 100, 10))
    assert pred == {} and why is not None and "could not be loaded" in why and str(model) in why
    fig = build_figure(load_session(bag), model_marks=True)
    ax = next(a for a in fig.axes if a.get_title().startswith("Tip response PSD"))
    assert any("could not be loaded" in t.get_text() for t in ax.texts)


def test_report_rms_is_the_session_summarys_over_its_statistics_window(session) -> None:
    """The report's laser RMS was the whole bag's (start-up included), about 1 dB from the session summary's
    for the same bag, and neither said which. It is now over the session's statistics window: the
    summary's measured RMS, and an independent reader's RMS over the stamps from the plant's start plus
    ``statistics_start_s``."""
    from rosbags.highlevel import AnyReader

    from wingtunnel.report.summary import session_summary

    bag, summary = session
    out = session_summary(load_session(bag))
    assert out["rms_window"].startswith("from 5.00 s of simulated time")
    sup = summary["suppression"]["laser_rms_m"]
    start = None
    sums: dict[str, list[float]] = {}
    with AnyReader([bag]) as reader:
        for c, _, raw in reader.messages([c for c in reader.connections if c.topic == "/diagnostics"]):
            for st in reader.deserialize(raw, c.msgtype).status:
                kv = {k.key: k.value for k in st.values}
                if st.hardware_id == "plant_sim" and kv.get("sim_start_ns", "None") != "None":
                    start = int(kv["sim_start_ns"]) + 5_000_000_000
            if start is not None:
                break
        assert start is not None
        lasers = [c for c in reader.connections if c.topic.startswith("/wing/laser/")]
        for c, _, raw in reader.messages(lasers):
            m = reader.deserialize(raw, c.msgtype)
            if m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec >= start:
                d = m.range - 0.5 * (m.min_range + m.max_range)
                sums.setdefault(c.topic.rsplit("/", 1)[1], []).append(d)
    for s in ("tip_le", "tip_te"):
        ind = math.sqrt(float(np.mean(np.square(sums[s]))))
        assert out[f"rms_displacement_{s}_m"] == pytest.approx(ind, rel=1e-9)
        assert out[f"rms_displacement_{s}_m"] == pytest.approx(sup[s]["measured"], rel=1e-5)
