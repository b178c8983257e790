"""Session files: defaults, overrides, one-line errors naming the key (also through the CLI)."""

from __future__ import annotations

from pathlib import Path

import pytest

from wingtunnel.cli.main import main
from wingtunnel.config.session import load_session, node_parameters
from wingtunnel.errors import ConfigError


def test_builtin_default_session_is_valid() -> None:
    cfg = load_session(None)
    assert cfg["model"] == "wing-baseline"
    assert cfg["controller"]["enabled"] is True
    assert cfg["gust"]["type"] != "none"
    params = node_parameters(cfg, ["tip_le", "tip_te"])
    assert params["stopper"]["sensors"] == ["tip_le", "tip_te"]
    assert params["plant_sim"]["gust"]["seed"] != params["plant_sim"]["seed"]


@pytest.mark.parametrize(
    ("text", "key"),
    [
        ("duration_s: -3\n", "session.duration_s"),
        ("gust: {type: hurricane}\n", "session.gust.type"),
        ("controller: {rate_hz: 333}\n", "session.controller.rate_hz"),
        ("airspeed: {kind: constant, airspeed_m_s: .nan}\n", "session.airspeed.airspeed_m_s"),
        ("stopper: {displacment_limit_m: 0.01}\n", "session.stopper.displacment_limit_m"),
        ("sensors: [{name: tip_le, standoff_m: 0}]\n", "session.sensors[0].standoff_m"),
        (
            "airspeed: {kind: ramp, start_m_s: 10, end_m_s: 20, ramp_start_s: 5, ramp_end_s: 2}\n",
            "session.airspeed.ramp_end_s",
        ),
        ("plant: {dt_ns: 300000}\n", "session.plant.sensor_period_ns"),
        ("backend: zmq\n", "session.backend"),
        ("dds: {controller_backend: inproc}\n", "session.dds.controller_backend"),
        ("durration_s: 3\n", "session.durration_s"),
        ("stopper: {logic: v1}\n", "session.stopper.logic"),  # retired in issue 13: one code path
    ],
)
def test_bad_session_keys_are_one_line_errors(tmp_path: Path, text: str, key: str) -> None:
    f = tmp_path / "s.yaml"
    f.write_text(text)
    with pytest.raises(ConfigError) as exc:
        load_session(f)
    msg = str(exc.value)
    assert msg.startswith(key + ":") and "\n" not in msg


def test_cli_prints_one_line_without_traceback(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "s.yaml"
    f.write_text("gust: {type: hurricane}\n")
    assert main(["session", str(f), "--backend", "inproc"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "session.gust.type" in err and "Traceback" not in err
    g = tmp_path / "bad.yaml"
    g.write_text("model: [unclosed\n")
    assert main(["session", str(g)]) == 2
    assert "invalid YAML" in capsys.readouterr().err
    assert main(["session", str(tmp_path / "missing.yaml")]) == 2
    assert "no such configuration file" in capsys.readouterr().err
    assert main(["session", "--ramp-m-s", "10-20", "--backend", "inproc"]) == 2
    assert "--ramp-m-s" in capsys.readouterr().err


def test_a_nodes_own_backend_on_an_inproc_session_is_a_one_line_error(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "s.yaml"
    f.write_text("dds: {stopper_backend: dds}\n")
    assert main(["session", str(f), "--backend", "inproc"]) == 2
    err = capsys.readouterr().err.strip()
    assert "session.dds.stopper_backend" in err and "inproc" in err and "\n" not in err


def test_a_monitored_sensor_the_plant_does_not_publish_is_refused_naming_it() -> None:
    """A typo in stopper.monitored_sensors used to be accepted: the stopper then watched a laser that never
    delivered, and never stepped (review)."""
    from wingtunnel.config.session import validate_session

    cfg = validate_session({"sensors": [{"name": "tip_le"}, {"name": "tip_te"}],
                            "stopper": {"monitored_sensors": ["tip_lee"]}})
    with pytest.raises(ConfigError, match=r"session.stopper.monitored_sensors: unknown sensor 'tip_lee'"):
        node_parameters(cfg)
    cfg = validate_session({"stopper": {"monitored_sensors": ["tip_te"]}})  # the model's lasers
    with pytest.raises(ConfigError, match=r"unknown sensor 'tip_te'; the plant publishes mid_le"):
        node_parameters(cfg, sensors=["mid_le"])
    assert node_parameters(cfg, sensors=["tip_te", "mid_le"])["stopper"]["monitored_sensors"] == ["tip_te"]


@pytest.mark.parametrize(
    ("steps", "key", "value"),
    [
        ("[[0, 40], [0.5, 250]]", "session.airspeed.steps[1]", "250"),  # above the constant's 200 m/s
        ("[[-1, 40]]", "session.airspeed.steps[0]", "-1"),
        ("[[0, -50]]", "session.airspeed.steps[0]", "-50"),
        ("[[0, .nan]]", "session.airspeed.steps[0]", "nan"),
        ("[5]", "session.airspeed.steps[0]", "5"),
        ("[[0, fast]]", "session.airspeed.steps[0]", "fast"),
        ("[[0, 40, 1]]", "session.airspeed.steps[0]", "1"),
        ("[[1, 40], [0.5, 45]]", "session.airspeed.steps[1]", "0.5"),
    ],
)
def test_airspeed_steps_are_range_checked_naming_the_step(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], steps: str, key: str, value: str) -> None:
    """Steps took any airspeed and time (250 m/s ran, where a constant airspeed stops at 200), a step that was
    not a pair was a traceback, and -50 m/s was refused naming airspeed_m_s (review)."""
    f = tmp_path / "s.yaml"
    f.write_text(f"backend: inproc\nbag: {{enabled: false}}\nairspeed: {{kind: steps, steps: {steps}}}\n")
    with pytest.raises(ConfigError) as exc:
        load_session(f)
    msg = str(exc.value)
    assert msg.startswith(key + ":") and value in msg and "\n" not in msg
    assert main(["session", str(f)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and key in err and "Traceback" not in err
    limit = load_session(None, {"airspeed": {"kind": "constant", "airspeed_m_s": 200.0}})  # the same limit
    assert load_session(None, {"airspeed": {"kind": "steps", "steps": [[0, 40], [0.5, 200]]}})[
        "airspeed"]["steps"][-1][1] == limit["airspeed"]["airspeed_m_s"]


@pytest.mark.parametrize(
    ("text", "key", "applies"),
    [
        ("airspeed: {start_m_s: 45, end_m_s: 62, ramp_end_s: 1}\n", "session.airspeed.start_m_s",
         "applies to kind 'ramp', but kind is 'constant'"),
        ("airspeed: {kind: ramp, start_m_s: 45, end_m_s: 62, airspeed_m_s: 50}\n",
         "session.airspeed.airspeed_m_s", "applies to kind 'constant', but kind is 'ramp'"),
        ("airspeed: {kind: constant, steps: [[0, 40]]}\n", "session.airspeed.steps", "kind 'steps'"),
        ("gust: {sigma_m_s: 1.0}\n", "session.gust.sigma_m_s",
         "applies to type 'dryden', but type is 'white'"),
        ("gust: {type: sine, duration_s: 0.2}\n", "session.gust.duration_s", "type 'one-minus-cosine'"),
        ("gust: {type: dryden, bandwidth_hz: 20}\n", "session.gust.bandwidth_hz", "type 'white'"),
    ],
)
def test_keys_of_another_airspeed_kind_or_gust_type_are_refused(
        tmp_path: Path, text: str, key: str, applies: str) -> None:
    """A ramp's keys without kind: ramp were ignored: the session ran at the constant default 20 m/s
    (review)."""
    f = tmp_path / "s.yaml"
    f.write_text(text)
    with pytest.raises(ConfigError) as exc:
        load_session(f)
    msg = str(exc.value)
    assert msg.startswith(key + ":") and applies in msg and "\n" not in msg


def test_an_option_changing_the_airspeed_kind_or_gust_type_drops_the_files_keys_of_the_old_one(
        tmp_path: Path) -> None:
    f = tmp_path / "s.yaml"
    f.write_text("airspeed: {kind: constant, airspeed_m_s: 40}\ngust: {type: dryden, sigma_m_s: 1.0, "
                 "rms_rad: 0.01}\n")
    cfg = load_session(f, {"airspeed": {"kind": "ramp", "start_m_s": 40.0, "end_m_s": 50.0},
                           "gust": {"type": "white"}})
    assert cfg["airspeed"]["kind"] == "ramp" and cfg["airspeed"]["end_m_s"] == 50.0
    assert cfg["gust"]["type"] == "white" and cfg["gust"]["rms_rad"] == 0.01  # applies to every type
    assert load_session(f, {"gust": {"sigma_m_s": 2.0}})["gust"]["sigma_m_s"] == 2.0  # same type: merged


@pytest.mark.parametrize(
    ("text", "key", "needle"),
    [
        ("sensors: [{name: nope}]\n", "session.sensors[0].name",
         "unknown laser 'nope'; the model has tip_le"),
        ("sensors: [{name: tip_le}, {name: tip_le}]\n", "session.sensors[1].name",
         "'tip_le' is listed twice"),
        ("plant: {initial_state: [1.0, 2.0]}\n", "session.plant.initial_state", "got 2"),
    ],
)
def test_values_only_the_model_checks_are_one_line_errors_before_the_session_starts(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, key: str, needle: str) -> None:
    """An unknown laser and an initial state of the wrong length were tracebacks of the plant (review)."""
    from wingtunnel.nodes.models import laser_names, load_node_model

    cfg = load_session(None, {"sensors": [{"name": "tip_le"}, {"name": "tip_te"}],
                              "plant": {"initial_state": [0.0] * load_node_model("wing-baseline")
                                        .state_space(0.0).n_states}})
    assert node_parameters(cfg)["plant_sim"]["lasers"][1]["name"] == "tip_te"  # the right ones pass
    f = tmp_path / "s.yaml"
    f.write_text("backend: inproc\nbag: {enabled: false}\nstopper: {monitored_sensors: [tip_le]}\n" + text)
    with pytest.raises(ConfigError) as exc:
        node_parameters(load_session(f))
    msg = str(exc.value)
    assert msg.startswith(key + ":") and needle in msg and "\n" not in msg
    if "unknown laser" in needle:
        assert ", ".join(laser_names("wing-baseline")) in msg
    assert main(["session", str(f), "--duration-s", "0.1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and key in err and "Traceback" not in err


def test_the_stopper_model_override_is_refused_in_a_session(tmp_path: Path) -> None:
    """model_overrides: {stopper: deployed} flew the wing with the mass deployed while the stopper reported
    stowed and its airspeed trigger was off (review)."""
    f = tmp_path / "s.yaml"
    f.write_text("model_overrides: {stopper: deployed}\n")
    with pytest.raises(ConfigError, match=r"^session\.model_overrides\.stopper: ") as exc:
        load_session(f)
    assert "\n" not in str(exc.value)
    assert load_session(None, {"model_overrides": {"stopper_mass_kg": 1.0}})["model_overrides"] == {
        "stopper_mass_kg": 1.0}


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--no-bag", "--report"], "--report: needs the session's bag"),
        (["--bag", "{tmp}/b", "--no-bag"], "--bag {tmp}/b: contradicts --no-bag"),
        (["--report-out", "{tmp}/r"], "--report-out {tmp}/r: applies with --report only"),
        (["--foxglove-host", "127.0.0.2"], "--foxglove-host 127.0.0.2: applies with --foxglove only"),
        (["--foxglove", "8799", "--foxglove-host", "0.0.0.0"],
         "--foxglove-host 0.0.0.0: expected a loopback"),
        (["--foxglove", "70000"], "--foxglove 70000: expected a port 0..65535"),
        (["--report", "--report-out", "{tmp}/f/r"], "--report-out: cannot write {tmp}/f/r"),
        (["{tmp}/nobag.yaml", "--report"], "--report: needs the session's bag, and the session file records"),
    ],
)
def test_contradictory_session_options_are_refused_before_anything_starts(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, args: list[str],
        needle: str) -> None:
    """--no-bag --report ran the whole session, then said there was no report; --bag with --no-bag,
    --report-out without --report and --foxglove-host without --foxglove were ignored; a remote host's
    error named allow_remote=True, which the CLI does not have (review)."""
    import wingtunnel.nodes.session_run as session_run

    def never(*a: object, **k: object) -> None:
        raise AssertionError("the session started")

    monkeypatch.setattr(session_run, "run_session", never)
    (tmp_path / "f").write_text("x\n")
    (tmp_path / "nobag.yaml").write_text("backend: inproc\nbag: {enabled: false}\n")
    argv = ["session", *(a.format(tmp=tmp_path) for a in args)]
    if not argv[1].endswith(".yaml"):
        argv[1:1] = ["--backend", "inproc"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle.format(tmp=tmp_path) in err and "allow_remote" not in err


def test_session_bag_dir_records_even_where_the_file_records_no_bag(tmp_path: Path) -> None:
    import argparse

    from wingtunnel.cli.session import add_arguments, overrides_from_args

    p = argparse.ArgumentParser()
    add_arguments(p)
    f = tmp_path / "nobag.yaml"
    f.write_text("bag: {enabled: false}\n")
    args = p.parse_args([str(f), "--bag", str(tmp_path / "b")])
    cfg = load_session(f, overrides_from_args(args))
    assert cfg["bag"] == {"enabled": True, "dir": str(tmp_path / "b")}


def test_session_help_says_which_backends_are_secure(capsys: pytest.CaptureFixture[str]) -> None:
    """--secure's help said '(rclpy backend)', while dds is the default and supported (docs/security.md)."""
    with pytest.raises(SystemExit):
        main(["session", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    secure = text[text.rindex("--secure KEYSTORE"):]
    assert "(rclpy backend)" not in text and "dds backend" in secure[:200] and "not inproc" in secure[:200]


def test_a_validated_session_written_back_to_a_file_validates_again(tmp_path: Path) -> None:
    """Tools and tests write a validated session (every key of every airspeed kind and gust type filled in
    with its default) back to a file: the check of keys of another kind lets defaults through."""
    import json

    import yaml

    cfg = load_session(None, {"airspeed": {"kind": "ramp", "start_m_s": 40.0, "end_m_s": 50.0},
                              "gust": {"type": "dryden", "sigma_m_s": 1.0}})
    f = tmp_path / "s.yaml"
    f.write_text(yaml.safe_dump(json.loads(json.dumps(cfg))))
    assert load_session(f) == cfg


def test_session_backend_option_takes_the_schemas_backends(monkeypatch: pytest.MonkeyPatch) -> None:
    """--backend's help offered 'auto' (the built-in session's own value) but argparse refused it (review):
    the option's choices are the session schema's, and auto resolves as the file's auto does."""
    import argparse

    import wingtunnel.nodes.session_run as session_run
    from wingtunnel.cli.session import add_arguments, overrides_from_args
    from wingtunnel.config.session import SESSION_SCHEMA
    from wingtunnel.transport import rclpy_available

    p = argparse.ArgumentParser()
    add_arguments(p)
    action = next(a for a in p._actions if "--backend" in a.option_strings)
    assert set(action.choices) == set(next(f for f in SESSION_SCHEMA if f.name == "backend").choices)
    ran: list[str] = []

    def fake_run(cfg: object, backend: str, **kw: object) -> dict:
        ran.append(backend)
        raise SystemExit(0)

    monkeypatch.setattr(session_run, "run_session", fake_run)
    with pytest.raises(SystemExit):
        main(["session", "--backend", "auto", "--duration-s", "1", "--no-bag"])
    assert ran == ["rclpy" if rclpy_available() else "dds"]
    assert load_session(None, overrides_from_args(p.parse_args(["--backend", "auto"])))["backend"] == "auto"
