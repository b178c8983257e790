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
