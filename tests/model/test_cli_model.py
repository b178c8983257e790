"""`wingtunnel modes` / `wingtunnel flutter`: JSON contract and one-line errors (run as subprocesses)."""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import pytest

from wingtunnel.cli.main import main

ROOT = Path(__file__).resolve().parents[2]
EXE = ROOT / ".venv" / "bin" / "wingtunnel"
GOLAND = Path(__file__).parent / "data" / "goland-wing.yaml"

pytestmark = pytest.mark.skipif(not EXE.exists(), reason="needs the README set-up (.venv/bin/wingtunnel)")


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(EXE), *args], capture_output=True, text=True, timeout=300, check=False)


def test_modes_typical_section_json() -> None:
    r = _run("modes", "typical-section", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    # eq. 2.8 at qbar = 0: 0.84 p^4 + 1.04 p^2 + 0.04 = 0
    disc = math.sqrt(1.04 ** 2 - 4 * 0.84 * 0.04)
    w = sorted(math.sqrt((1.04 + s * disc) / (2 * 0.84)) for s in (-1, 1))
    assert out["frequencies_nondim"] == pytest.approx(w, rel=1e-9)
    assert out["frequencies_hz"] == sorted(out["frequencies_hz"])
    assert out["speed_unit"] == "nondim"


def test_flutter_typical_section_json_contract() -> None:
    r = _run("flutter", "typical-section", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    for key in ("first_instability", "flutter_speed_m_s", "flutter_frequency_hz", "divergence_speed_m_s",
                "flutter_speed_nondim", "divergence_speed_nondim", "reversal_speed_nondim"):
        assert key in out
    assert out["first_instability"] == "flutter"
    assert out["divergence_speed_nondim"] == pytest.approx(2.88, rel=0.01)   # section 2.3
    assert out["reversal_speed_nondim"] == pytest.approx(2.40, rel=0.01)     # section 2.3
    assert out["flutter_speed_nondim"] == pytest.approx(1.964, abs=0.002)    # eq. 2.8 (text: 1.90)
    assert out["flutter_speed_m_s"] is None
    assert out["coalescing_modes"] == [1, 2]  # plunge and pitch coalesce (section 2.3)


def test_flutter_beam_json_and_plot(tmp_path: Path) -> None:
    png = tmp_path / "vg.png"
    r = _run("flutter", str(GOLAND), "--json", "--plot", str(png))
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["first_instability"] == "flutter"
    assert isinstance(out["flutter_speed_m_s"], float) and isinstance(out["flutter_frequency_hz"], float)
    # Goland (1945): 137.2 m/s, 70.7 rad/s with exact Theodorsen strip theory
    assert out["exact_theodorsen"]["flutter_speed"] == pytest.approx(137.2, rel=0.01)
    assert out["exact_theodorsen"]["flutter_frequency_hz"] == pytest.approx(70.7 / (2 * math.pi), rel=0.02)
    # the one-pole approximation of eq. 5.7 stays within a few per cent
    assert out["flutter_speed_m_s"] == pytest.approx(137.2, rel=0.03)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("args", [
    ("flutter", "no-such-config", "--json"),
    ("modes", "/nonexistent/wing.yaml"),
    ("flutter", "typical-section", "--fiber-deg", "-15"),
    ("flutter", "typical-section", "--aero", "quasi"),
    ("modes", str(GOLAND), "--air-density-kg-m3", "-1"),
])
def test_cli_errors_are_one_line(args: tuple[str, ...]) -> None:
    r = _run(*args)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert "Traceback" not in r.stderr
    assert r.stdout == ""


@pytest.mark.parametrize(("yaml_text", "needle"), [
    ("model: beam\nsemispan_m: 1\n", "chord_m: missing required key"),
    ("model: airship\n", "model: expected one of"),
    ("semispan_m: 1\n", "model: expected one of"),
    ("model: beam\n  bad: [\n", "invalid YAML"),
    ("model: typical_section\nmass_ratio: .nan\n", "mass_ratio"),
    ("model: typical_section\nmas_ratio: 20\n", "did you mean 'mass_ratio'"),
])
def test_config_errors_in_process(tmp_path: Path, capsys: pytest.CaptureFixture[str], yaml_text: str,
                                  needle: str) -> None:
    path = tmp_path / "c.yaml"
    path.write_text(yaml_text)
    assert main(["modes", str(path), "--json"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1
    assert needle in err


def test_overrides_reach_the_model(capsys: pytest.CaptureFixture[str]) -> None:
    # halving the density doubles the mass ratio: divergence speed scales with sqrt(mu)
    assert main(["flutter", "typical-section", "--air-density-kg-m3", str(1.225 / 2), "--max-speed-m-s", "5",
                 "--json", "--speeds", "50"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["divergence_speed_nondim"] == pytest.approx(2.8867513 * math.sqrt(2), rel=1e-4)


@pytest.mark.parametrize("parent", ["nodir", "f.yaml"])
def test_flutter_plot_that_cannot_be_written_is_refused_before_the_sweep(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch,
        parent: str) -> None:
    """--plot below a file was a traceback after the sweep (review)."""
    import wingtunnel.cli.flutter as flutter

    def never(*a: object, **k: object) -> None:
        raise AssertionError("swept before the plot path was checked")

    monkeypatch.setattr(flutter, "analyse", never)
    (tmp_path / "f.yaml").write_text("x\n")
    png = tmp_path / parent / "x.png"
    assert main(["flutter", "typical-section", "--plot", str(png), "--speeds", "20"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"--plot: cannot write {png}" in err


def _help(capsys: pytest.CaptureFixture[str], command: str) -> str:
    with pytest.raises(SystemExit) as exc:
        main([command, "--help"])
    assert exc.value.code == 0
    return " ".join(capsys.readouterr().out.split())  # argparse wraps lines


def test_modes_offers_no_sweep_option_and_both_have_meaningful_metavars(
        capsys: pytest.CaptureFixture[str]) -> None:
    """modes took --max-speed-m-s -5 and ignored it; the metavars read STOPPER, AIR, FIBER (review)."""
    modes = _help(capsys, "modes")
    assert "--max-speed-m-s" not in modes
    for text in ("--stopper {stowed,deployed}", "--aero {steady,unsteady}", "--air-density-kg-m3 RHO",
                 "--fiber-deg DEG", "--stopper-mass-kg KG"):
        assert text in modes
    assert "STOPPER" not in modes and " AIR " not in modes
    assert "--max-speed-m-s U" in _help(capsys, "flutter")
    with pytest.raises(SystemExit) as exc:
        main(["modes", "wing-baseline", "--max-speed-m-s", "-5"])
    assert exc.value.code == 2
    assert "unrecognized arguments: --max-speed-m-s" in capsys.readouterr().err
