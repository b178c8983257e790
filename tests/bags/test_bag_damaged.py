"""Damaged bags give one-line errors that say what is wrong, and `wingtunnel bag repair` mends what it can
(found in review: tracebacks from a corrupt metadata.yaml, a non-MCAP file "repaired" into an empty bag)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from bag_synth import JAZZY, SyntheticBag
from rosbags.highlevel import AnyReader


def _cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "wingtunnel", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=300)


def _one_line_error(out: subprocess.CompletedProcess[str]) -> str:
    assert out.returncode == 2, (out.stdout, out.stderr)
    assert "Traceback" not in out.stderr
    lines = [ln for ln in out.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, out.stderr
    return lines[0]


def _count(bag: Path) -> int:
    with AnyReader([bag], default_typestore=JAZZY) as reader:
        return sum(1 for _ in reader.messages())


METADATA_DAMAGE = {
    "not_yaml": ("rosbag2_bagfile_information:\n  version: 9\n  duration: [\n", "not valid YAML"),
    "empty": ("", "empty"),
    "foreign": ("foo: bar\n", "rosbag2_bagfile_information"),
    "no_starting_time": (None, "starting_time"),
}


@pytest.mark.parametrize("kind", sorted(METADATA_DAMAGE))
def test_a_damaged_metadata_yaml_is_a_one_line_error_and_repair_rewrites_it(
        synthetic_bag: SyntheticBag, tmp_path: Path, kind: str) -> None:
    bag = tmp_path / synthetic_bag.path.name
    shutil.copytree(synthetic_bag.path, bag)
    meta = bag / "metadata.yaml"
    text, what = METADATA_DAMAGE[kind]
    if text is None:
        data = yaml.safe_load(meta.read_text())
        del data["rosbag2_bagfile_information"]["starting_time"]
        text = yaml.safe_dump(data)
    meta.write_text(text)
    for command in (["bag", "info", str(bag)], ["replay", str(bag)],
                    ["report", str(bag), "--out", str(tmp_path / "report")]):
        line = _one_line_error(_cli(*command))
        assert "metadata.yaml" in line and what in line, (command, line)
    out = _cli("bag", "repair", str(bag))
    assert out.returncode == 0, out.stderr
    assert "nothing to repair" not in out.stdout and "metadata.yaml rewritten" in out.stdout
    info = yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]
    assert info["message_count"] == _count(bag) == sum(len(v) for v in synthetic_bag.written.values())
    assert _cli("bag", "info", str(bag)).returncode == 0


def test_a_file_that_is_not_mcap_is_refused_by_repair_and_named_by_the_readers(tmp_path: Path) -> None:
    """`bag repair` "repaired" a file that is not MCAP at all into an empty bag (and with --no-keep-partial
    deleted it); info, replay and report called it "not a complete MCAP file ... try wingtunnel bag
    repair"."""
    bag = tmp_path / "notmcap"
    bag.mkdir()
    content = b"time,range\n0.0,0.1\n" * 10
    (bag / "notmcap_0.mcap").write_bytes(content)
    line = _one_line_error(_cli("bag", "repair", str(bag), "--no-keep-partial"))
    assert "not an MCAP file" in line
    assert sorted(p.name for p in bag.iterdir()) == ["notmcap_0.mcap"]
    assert (bag / "notmcap_0.mcap").read_bytes() == content
    for command in (["bag", "info", str(bag)], ["replay", str(bag)],
                    ["report", str(bag), "--out", str(tmp_path / "report")],
                    ["bag", "info", str(bag / "notmcap_0.mcap")]):
        line = _one_line_error(_cli(*command))
        assert "not an MCAP file" in line and "repair" not in line, (command, line)


@pytest.mark.parametrize("size", [0, 8, 36, 50])
def test_an_empty_or_short_mcap_file_is_a_one_line_error_with_its_reason(
        synthetic_bag: SyntheticBag, tmp_path: Path, size: int) -> None:
    """Valid MCAP magic but under 37 bytes gave an OSError traceback (the reader seeks to the footer before
    the start of the file); a 0-byte file gave an empty reason, "not a complete MCAP file ()"."""
    head = next(synthetic_bag.path.glob("*.mcap")).read_bytes()[:size]
    path = tmp_path / "short.mcap"
    path.write_bytes(head)
    line = _one_line_error(_cli("bag", "info", str(path)))
    assert "not a complete MCAP file (" in line and "()" not in line
    reason = line.split("not a complete MCAP file (", 1)[1].split(")")[0]
    assert reason.strip(), line
