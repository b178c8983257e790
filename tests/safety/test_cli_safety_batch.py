"""``wingtunnel safety-batch``: one JSON object on stdout, one-line errors."""

from __future__ import annotations

import json

import pytest

from wingtunnel.cli.main import main


def test_bad_arguments_are_one_line_errors(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["safety-batch", "--duration-s", "-1"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "--duration-s" in err


@pytest.mark.slow
def test_small_batch_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert (
        main(
            [
                "safety-batch",
                "--seeds",
                "1",
                "--duration-s",
                "3",
                "--ramp-seeds",
                "0",
                "--jobs",
                "1",
                "--json",
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    d = json.loads(out)
    assert d["gust_runs"]["off"]["runs"] == 1
    assert d["gust_runs"]["off"]["false_alarms"] == 0
    assert 40.0 < d["stowed_flutter_speed_m_s"] < 70.0
    assert d["gust_airspeed_m_s"] == pytest.approx(0.8 * d["stowed_flutter_speed_m_s"])
    assert len(d["runs"]) == 1 and d["runs"][0]["deployed"] is False


def test_a_log_that_cannot_be_written_is_refused_before_the_runs(
        tmp_path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    """--log into a missing directory was a traceback after the model's flutter analysis (review)."""
    import wingtunnel.model.registry as registry

    def never(*a, **k):
        raise AssertionError("the model was loaded before the log path was checked")

    monkeypatch.setattr(registry, "load_model", never)
    log = tmp_path / "nodir" / "x.log"
    assert main(["safety-batch", "--log", str(log), "--seeds", "1", "--ramp-seeds", "0", "--jobs", "1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"--log: cannot write {log}" in err


@pytest.mark.parametrize(
    ("option", "value"),
    [("--jobs", "-1"), ("--seed-base", "-5"), ("--duration-s", "inf"), ("--gust-deg", "inf"),
     ("--gust-deg", "nan"), ("--ramp-rate-m-s2", "inf"), ("--seeds", "-1")],
)
def test_numeric_options_are_finite_and_in_range(capsys: pytest.CaptureFixture[str], option: str,
                                                  value: str) -> None:
    """--duration-s inf and --gust-deg inf gave NaN results and JSON with NaN/Infinity tokens, --jobs -1
    and --seed-base -5 were taken (review)."""
    assert main(["safety-batch", "--seeds", "1", "--ramp-seeds", "0", option, value, "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.count("\n") == 1
    assert f"error: {option}: expected" in captured.err and value in captured.err
