"""``wingtunnel design`` and ``wingtunnel cost-curves`` on the typical section (fast) and their contracts."""

from __future__ import annotations

import json

import pytest

from wingtunnel.cli.main import main
from wingtunnel.control.schedule import load_schedule

pytest.importorskip("wingtunnel.model.registry")


def test_design_json_contract(capsys) -> None:
    rc = main(["design", "typical-section", "--aero", "unsteady", "--airspeed-m-s", "1.71",
               "--actuators", "strain_bending,strain_torsion", "--rho", "1e-2", "--json"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("closed_loop_stable", "open_loop_flutter_speed_m_s", "closed_loop_flutter_speed_m_s",
                "gust_rms_reduction_db", "rms_command"):
        assert key in out
    assert out["closed_loop_stable"] is True
    assert set(out["rms_command"]) == {"strain_bending", "strain_torsion"}
    assert out["closed_loop_flutter_speed_m_s"] is None or (
        out["closed_loop_flutter_speed_m_s"] > out["open_loop_flutter_speed_m_s"])
    assert out["gust_rms_reduction_db"] > 0


def test_design_schedule_out_and_refusal(tmp_path, capsys) -> None:
    f = tmp_path / "ts.npz"
    rc = main(["design", "typical-section", "--aero", "unsteady", "--airspeed-m-s", "1.5:1.8:3",
               "--actuators", "strain_bending", "--rho", "1e-2", "--out", str(f), "--json"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert out["schedule"]["airspeeds_m_s"] == pytest.approx([1.5, 1.65, 1.8])
    s = load_schedule(f, config_hash=out["config_hash"])
    assert s.actuators == ("strain_bending",)
    with pytest.raises(Exception, match="config hash"):
        load_schedule(f, config_hash="0" * 16)


def test_user_errors_are_one_line(capsys) -> None:
    rc = main(["design", "typical-section", "--airspeed-m-s", "1.71", "--actuators", "flap"])
    err = capsys.readouterr().err
    assert rc == 2 and "actuators: unknown actuator 'flap'" in err and "Traceback" not in err
    rc = main(["design", "typical-section", "--airspeed-m-s", "1:2:3", "--actuators", "te_flap"])
    assert rc == 2 and "needs --out" in capsys.readouterr().err


def test_design_airspeed_outside_the_tunnels_range_is_one_line(tmp_path, capsys) -> None:
    """Above plant_sim's airspeed bound (the session's too) the design is refused up front, one line: at
    1e9 m/s it had printed scipy's overflow warnings, then blamed the controller rate."""
    from wingtunnel.nodes.plant_sim import AIRSPEED_M_S

    top = AIRSPEED_M_S.le
    for text in ("1e9", f"10:{2 * top:g}:3"):
        rc = main(["design", "typical-section", "--airspeed-m-s", text, "--actuators", "te_flap"])
        err = capsys.readouterr().err
        assert rc == 2 and err.count("\n") == 1, err
        assert f"<= {top:g}" in err and repr(text) in err and "Warning" not in err, err
    rc = main(["cost-curves", "typical-section", "--actuators", "te_flap", "--airspeed-m-s", "1e9",
               "--plot", str(tmp_path / "c.png")])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and f"<= {top:g}" in err and "1e+09" in err, err
    rc = main(["design", "typical-section", "--airspeed-m-s", f"{top:g}", "--actuators", "te_flap"])
    err = capsys.readouterr().err
    assert "Warning" not in err and "--airspeed-m-s" not in err, err


def test_cost_curves_plot(tmp_path, capsys) -> None:
    png = tmp_path / "c.png"
    rc = main(["cost-curves", "typical-section", "--actuators", "strain_bending,le_flap",
               "--points-per-decade", "1", "--plot", str(png), "--json"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert [c["actuators"] for c in out["curves"]] == [["strain_bending"], ["le_flap"],
                                                        ["strain_bending", "le_flap"]]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_design_rho_auto_predicts_what_a_session_measures(capsys) -> None:
    from wingtunnel.control.autorho import SIGMA_MARGIN

    rc = main(["design", "wing-baseline", "--airspeed-m-s", "48", "--actuators",
               "piezo_inboard,piezo_outboard",
               "--json"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    auto = out["rho_auto"]
    assert out["rho"] == auto["rho"] and auto["criterion_met"] is True
    pred = out["prediction"]
    assert pred["airspeed_m_s"] == 48.0
    ol, cl = pred["open_loop"], pred["closed_loop"]
    assert set(ol["laser_rms_m"]) == {"tip_le", "tip_te", "mid_le", "mid_te"}
    assert cl["tip_rms_m"] < ol["tip_rms_m"] and cl["mode1_rms"] < ol["mode1_rms"]
    assert pred["mode1_reduction_db"] > 0
    for a, v in cl["command_rms"].items():      # the criterion, from the reported figures
        assert SIGMA_MARGIN * v <= out["command_limit"][a]
    rc = main(["design", "wing-baseline", "--airspeed-m-s", "48", "--actuators", "flap", "--rho", "-1"])
    assert rc == 2 and "--rho: expected a number > 0 or 'auto'" in capsys.readouterr().err


def test_session_rho_is_validated_with_one_line() -> None:
    from wingtunnel.config.session import load_session
    from wingtunnel.errors import ConfigError

    with pytest.raises(ConfigError, match=r"session\.controller\.rho: expected 'auto' or a number > 0"):
        load_session(None, {"controller": {"rho": "lots"}})
    assert load_session(None, {"controller": {"rho": "1e-6"}})["controller"]["rho"] == "1e-6"


@pytest.mark.parametrize("value", ["1e-4", "0.0001", "'1e-4'", "3", "auto"])
def test_session_rho_takes_a_number_as_the_docs_say(tmp_path, value) -> None:
    """`controller: {rho: 1e-4}` was refused ("expected a string, got 0.0001"), although the docs say "'auto'
    or a number > 0" (review)."""
    from wingtunnel.config.session import load_session, node_parameters

    f = tmp_path / "s.yaml"
    f.write_text(f"controller: {{rho: {value}}}\n")
    rho = load_session(f)["controller"]["rho"]
    if value == "auto":
        assert rho == "auto"
    else:
        assert float(rho) == float(value.strip("'"))
    assert node_parameters(load_session(f), ["tip_le", "tip_te"])["controller"]["rho"] == rho


@pytest.mark.parametrize("value", ["0", "-1e-4", ".nan", ".inf", "true", "[1]", "null", "lots"])
def test_session_rho_refuses_what_is_not_a_number_above_zero(tmp_path, value) -> None:
    from wingtunnel.config.session import load_session
    from wingtunnel.errors import ConfigError

    f = tmp_path / "s.yaml"
    f.write_text(f"controller: {{rho: {value}}}\n")
    pattern = r"^session\.controller\.rho: expected 'auto' or a number > 0, got "
    with pytest.raises(ConfigError, match=pattern) as exc:
        load_session(f)
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize(
    "args",
    [
        ["design", "typical-section", "--airspeed-m-s", "1.5:1.8:3", "--actuators", "strain_bending", "--rho",
         "1e-2", "--out", "{nodir}/s.npz"],
        ["design", "typical-section", "--airspeed-m-s", "1.5:1.8:3", "--actuators", "strain_bending", "--rho",
         "1e-2", "--out", "{file}/s"],
        ["cost-curves", "typical-section", "--actuators", "strain_bending", "--points-per-decade", "1",
         "--plot", "{nodir}/c.png"],
        ["cost-curves", "typical-section", "--actuators", "strain_bending", "--points-per-decade", "1",
         "--plot", "{file}/c.png"],
    ],
)
def test_an_output_path_that_cannot_be_written_is_refused_before_the_computation(
        tmp_path, capsys, monkeypatch, args) -> None:
    """--out / --plot into a missing directory (or below a file) were tracebacks after the computation
    (review)."""
    import wingtunnel.control.cost as cost
    import wingtunnel.control.schedule as schedule

    def never(*a, **k):
        raise AssertionError("computed before the output path was checked")

    monkeypatch.setattr(schedule, "build_schedule", never)
    monkeypatch.setattr(cost, "cost_curves", never)
    (tmp_path / "f.yaml").write_text("x\n")
    argv = [a.format(nodir=tmp_path / "nodir", file=tmp_path / "f.yaml") for a in args]
    assert main(argv) == 2
    err = capsys.readouterr().err
    option = argv[-2]
    assert err.count("\n") == 1 and f"error: {option}: cannot write {tmp_path}" in err
    assert not (tmp_path / "nodir").exists()


@pytest.mark.parametrize(
    ("option", "value"),
    [("--points-per-decade", "-3"), ("--points-per-decade", "0"), ("--rho-decades", "inf:-8"),
     ("--rho-decades", "2:nan"), ("--airspeed-m-s", "nan"), ("--lqg-noise-percent", "inf")],
)
def test_cost_curves_numeric_options_are_finite_and_in_range(tmp_path, capsys, option, value) -> None:
    """--points-per-decade -3 was a traceback and 0 gave one rho; --rho-decades inf:-8 an OverflowError
    (review)."""
    png = tmp_path / "c.png"
    assert main(["cost-curves", "typical-section", "--actuators", "strain_bending", option, value,
                 "--plot", str(png)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"error: {option}: expected" in err and value in err
    assert not png.exists()


TS_DESIGN = ["design", "typical-section", "--aero", "unsteady", "--airspeed-m-s", "1.71", "--actuators",
             "strain_bending", "--rho", "1e-2"]


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        ([*TS_DESIGN, "--stopper", "deployed"], "--stopper deployed: model typical-section has no flutter"),
        (["cost-curves", "typical-section", "--stopper", "deployed", "--plot", "{tmp}/c.png"],
         "--stopper deployed: model typical-section has no flutter"),
        (["cost-curves", "typical-section", "--sensors", "nosuch", "--plot", "{tmp}/c.png"],
         "--sensors nosuch: applies with --lqg-noise-percent only"),
        (["cost-curves", "typical-section", "--sensors", "nosuch", "--lqg-noise-percent", "5", "--plot",
          "{tmp}/c.png"], "--sensors: unknown sensor 'nosuch'"),
    ],
)
def test_options_that_would_not_change_the_result_are_refused(tmp_path, capsys, args, needle) -> None:
    """--stopper deployed on a model without a stopper gave the stowed results labelled deployed, and
    cost-curves --sensors without --lqg-noise-percent was ignored (review)."""
    assert main([a.format(tmp=tmp_path) for a in args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err
    assert not (tmp_path / "c.png").exists()


def test_stopper_deployed_is_taken_for_a_wing_with_a_stopper() -> None:
    from wingtunnel.cli._control_args import check_stopper
    from wingtunnel.model.registry import load_model

    check_stopper(load_model("wing-baseline"), "deployed", 48.0)  # its state space depends on the position


@pytest.mark.parametrize(
    ("option", "value", "needle"),
    [
        ("--max-airspeed-m-s", "1.5",
         "--max-airspeed-m-s 1.5: expected a limit above the design airspeed 1.71"),
        ("--max-airspeed-m-s", "1.71", "--max-airspeed-m-s 1.71: expected a limit above the design airspeed"),
        ("--max-airspeed-m-s", "-1", "--max-airspeed-m-s: expected a number > 0, got -1"),
        ("--gust-airspeed-m-s", "-5", "--gust-airspeed-m-s: expected a number > 0, got -5"),
        ("--gust-rms-deg", "-1", "--gust-rms-deg: expected a number > 0 and <= 28.6, got -1"),
        ("--rate-hz", "nan", "--rate-hz: expected a number >= 100 and <= 2000, got nan"),
        ("--sensor-noise", "-1", "--sensor-noise: expected a number > 0, got -1"),
        ("--model-error", "inf", "--model-error: expected a number >= 0, got inf"),
        ("--sensors", "zz", "--sensors: unknown sensor 'zz'"),
    ],
)
def test_design_errors_name_the_option_and_the_value_typed(capsys, option, value, needle) -> None:
    """--max-airspeed-m-s below the design airspeed reported the lower stability bound as the closed-loop
    flutter speed; the messages named design keys (airspeed_m_s, gust_rms_rad) and derived values (-0.01745
    rad for -1 deg, -1/60 for a limit of -1) instead of the options typed (review)."""
    assert main([*TS_DESIGN, option, value]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err


@pytest.mark.parametrize("design", [TS_DESIGN, ["design", "wing-baseline", "--airspeed-m-s", "48",
                                                 "--actuators", "flap", "--rho", "1e-2"]])
def test_design_refuses_a_zero_gust_whose_rms_reduction_has_no_open_loop_rms(capsys, design) -> None:
    """--gust-rms-deg 0 was accepted (>= 0) and ended in a traceback, 'ValueError: math domain error', from
    20 log10(rms_ol / rms_cl) with rms_ol = 0 (review)."""
    assert main([*design, "--gust-rms-deg", "0", "--json"]) == 2
    cap = capsys.readouterr()
    assert cap.out == "" and cap.err.count("\n") == 1 and "Traceback" not in cap.err
    assert ("error: --gust-rms-deg: expected a number > 0 and <= 28.6, got 0.0 (the gust response, its RMS "
            "reduction, needs a gust)") in cap.err


def test_design_with_a_gust_whose_variance_underflows_says_why_it_has_no_reduction(capsys) -> None:
    """1e-160 deg is > 0 and passes the option's check, but its variance underflows to 0: the open-loop RMS
    was 0 and 20 log10(0 / rms_cl) a traceback ('math domain error'). The figure is now null with the
    reason, as design's other figures that cannot be computed (review)."""
    assert main(["design", "wing-baseline", "--airspeed-m-s", "48", "--actuators", "flap",
                 "--gust-rms-deg", "1e-160", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["gust_rms_reduction_db"] is None
    assert "open-loop RMS of perf_mode1 is zero" in out["gust_error"]


def test_design_max_airspeed_above_the_design_airspeed_bounds_the_search(capsys) -> None:
    assert main([*TS_DESIGN, "--max-airspeed-m-s", "2.5", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["flutter_search_limit_m_s"] == 2.5
    up = out["closed_loop_flutter_speed_m_s"]
    assert up is None or out["airspeed_m_s"] < up <= 2.5


def test_cost_curves_without_json_says_where_the_plot_went(tmp_path, capsys) -> None:
    """Without --json cost-curves printed nothing (review)."""
    png = tmp_path / "c.png"
    assert main(["cost-curves", "typical-section", "--actuators", "strain_bending,le_flap",
                 "--points-per-decade", "1", "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert str(png) in out and "3 cost curves" in out and png.is_file()


def test_cost_curves_help_says_what_the_default_airspeed_is(capsys) -> None:
    """The help read '... typical section 1.71, design point 1; else ...' (review)."""
    with pytest.raises(SystemExit):
        main(["cost-curves", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "design point 1" not in text and "0.99 x the open-loop flutter speed" in text
    assert "--sensors S[,S...] LQG sensors, with --lqg-noise-percent" in text


@pytest.mark.parametrize("config", ["wing-baseline", "typical-section"])
def test_cost_curves_refuses_zero_airspeed_as_design_does(tmp_path, capsys, config) -> None:
    """cost-curves --airspeed-m-s 0 was accepted (>= 0): every cost null, exit 0 and no reason (the typical
    section: '1 cost curve' and an empty plot) (review). design_lqg's rule and words, one line."""
    from wingtunnel.control.design import DesignParameters, design_lqg
    from wingtunnel.errors import DesignError
    from wingtunnel.model.registry import load_model

    png = tmp_path / "c.png"
    assert main(["cost-curves", config, "--airspeed-m-s", "0", "--points-per-decade", "1", "--plot", str(png),
                 "--json"]) == 2
    cap = capsys.readouterr()
    assert cap.out == "" and cap.err.count("\n") == 1 and not png.exists()
    with pytest.raises(DesignError) as design:  # what design refuses U = 0 with
        design_lqg(load_model(config), 0.0, DesignParameters(actuators=()))
    reason = str(design.value).removeprefix("airspeed")
    assert "not stabilisable" in reason
    assert f"wingtunnel cost-curves: error: --airspeed-m-s{reason}\n" == cap.err


def test_cost_curves_says_why_a_curve_has_no_point(tmp_path, capsys) -> None:
    """A curve whose every design failed was all nulls, exit 0, no reason (review): now a warning line naming
    the curve and the first failure, and the curve's 'error' in the JSON (null for a curve with points)."""
    from wingtunnel.control.cost import cost_point
    from wingtunnel.errors import DesignError
    from wingtunnel.model.registry import load_model

    png = tmp_path / "c.png"
    assert main(["cost-curves", "typical-section", "--airspeed-m-s", "1e-6", "--actuators",
                 "te_flap,strain_bending", "--points-per-decade", "1", "--plot", str(png), "--json"]) == 0
    cap = capsys.readouterr()
    curves = {"+".join(c["actuators"]): c for c in json.loads(cap.out)["curves"]}
    # the first rho's design on its own, the independent reference for the reason
    ss = load_model("typical-section").state_space(1e-6)
    with pytest.raises(DesignError) as first:
        cost_point(ss, ["te_flap"], 100.0)
    te = curves["te_flap"]
    assert te["rho"][0] == 100.0 and set(te["state_cost"]) == {None} and set(te["control_cost"]) == {None}
    assert te["error"] == f"rho 100: {first.value}"
    assert cap.err == f"wingtunnel cost-curves: warning: curve te_flap has no point: rho 100: {first.value}\n"
    for key in ("strain_bending", "te_flap+strain_bending"):
        assert curves[key]["error"] is None and None not in curves[key]["state_cost"]
