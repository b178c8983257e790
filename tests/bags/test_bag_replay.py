"""`wingtunnel replay` reproduces the recorded stopper decisions from a bag, and shows a readable diff when
the logic (here: its parameters) moves a deploy event."""

from __future__ import annotations

import itertools
import json
import subprocess
import sys
from pathlib import Path

import pytest
from bag_synth import mini_stopper_session

from wingtunnel.bags.reader import BagReader
from wingtunnel.bags.replay import extract_events, replay_bag

# The fake plant's displacement steps to 25 mm (> the 20 mm limit) at the 1200th 1 kHz sample (t = 1.200 s);
# with 5 consecutive readings required, the 5th exceeding reading is at t = 1.204 s.
STEP_MS, EXPECTED_DEPLOY_NS = 1200, 1_204_000_000


@pytest.fixture(scope="module")
def session_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("replay") / "stopper_session"
    mini_stopper_session(path, step_at_ms=STEP_MS)
    return path


def test_recorded_deploy_event_matches_closed_form(session_bag: Path) -> None:
    reader = BagReader(session_bag)
    msgs = [(m.topic, m.log_time_ns, m.msg) for m in reader.messages()]
    deploys = [e for e in extract_events(msgs, "stopper") if e.kind == "deploy"]
    assert [(e.t_ns, e.cause) for e in deploys] == [(EXPECTED_DEPLOY_NS, "displacement_limit")]


def test_replay_reproduces_events_exactly(session_bag: Path) -> None:
    res = replay_bag(session_bag, ["stopper"])
    assert res.parameters == {"stopper": "bag"}
    assert res.grid_ns == 1_000_000
    assert res.inputs["/wing/laser/tip_le"] == 2000
    assert res.recorded_events == res.replayed_events, "\n".join(res.event_diff())
    assert any(e.kind == "deploy" and e.t_ns == EXPECTED_DEPLOY_NS for e in res.replayed_events)
    assert any(e.kind == "speed_request" for e in res.replayed_events)
    assert res.identical


def test_moved_deploy_event_gives_readable_diff(session_bag: Path) -> None:
    res = replay_bag(session_bag, ["stopper"], param_overrides={"stopper": {"persistence_samples": 10}})
    assert not res.identical
    deploy = next(e for e in res.replayed_events if e.kind == "deploy")
    assert deploy.t_ns == EXPECTED_DEPLOY_NS + 5_000_000  # five more readings needed
    diff = "\n".join(res.event_diff())
    assert "-t=1.204000 s  stopper    deploy" in diff
    assert "+t=1.209000 s  stopper    deploy" in diff


def test_replay_cli_json(session_bag: Path) -> None:
    out = subprocess.run([sys.executable, "-m", "wingtunnel", "replay", str(session_bag), "--nodes",
                          "stopper", "--fast", "--json"], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["nodes"] == ["stopper"] and data["identical"] is True
    ev = next(e for e in data["recorded_events"] if e["kind"] == "deploy")
    assert set(ev) >= {"t_s", "node", "kind", "cause"}
    assert ev["t_s"] == pytest.approx(1.204) and ev["cause"] == "displacement_limit"
    assert data["recorded_events"] == data["replayed_events"]


def test_replay_cli_text_and_exit_status_on_difference(session_bag: Path) -> None:
    out = subprocess.run([sys.executable, "-m", "wingtunnel", "replay", str(session_bag), "--fast",
                          "--param", "stopper.displacement_limit_m=0.03"], capture_output=True, text=True)
    assert out.returncode == 1, out.stderr  # 25 mm never exceeds 30 mm: the deploy disappears
    assert "identical: NO" in out.stdout and "-t=1.204000 s  stopper    deploy" in out.stdout


def test_recorded_parameters_the_node_no_longer_has_are_ignored(tmp_path: Path) -> None:
    bag = tmp_path / "old"
    mini_stopper_session(bag, step_at_ms=300, duration_ms=500, recorded_extra={"retired_option": 3})
    res = replay_bag(bag, ["stopper"])
    assert "retired_option" in res.parameters["stopper"]
    assert res.identical


def test_a_bag_recorded_with_the_retired_v1_stopper_logic_replays_through_the_supervisor(tmp_path: Path
                                                                                          ) -> None:
    """``stopper.logic: v1`` was retired (issue 13). A bag that recorded it replays with the supervisor and
    says so; asking for v1 explicitly is a one-line error naming the key. The supervisor takes the same
    deploy as the recorded one here: 25 mm over the 20 mm limit, 5 samples of persistence."""
    bag = tmp_path / "v1"
    mini_stopper_session(bag, step_at_ms=300, duration_ms=500, recorded_extra={"logic": "v1"})
    res = replay_bag(bag, ["stopper"])
    assert "'v1' was retired; replayed with 'supervisor'" in res.parameters["stopper"]
    assert res.identical, "\n".join(res.event_diff())
    out = subprocess.run([sys.executable, "-m", "wingtunnel", "replay", str(bag), "--fast",
                          "--param", "stopper.logic=v1"], capture_output=True, text=True)
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "logic" in lines[0] and "retired" in lines[0], out.stderr


def test_replay_does_not_wait_for_the_sessions_subscribers(session_bag: Path) -> None:
    """A wall-clock session records ``wait_for_subscribers`` (its recorder, its other nodes) in the stopper's
    parameters; the replay has none of those subscribers and must not hold the replayed stopper's periodic
    ``/safety/state`` for them (it did: the replayed states were missing until the 30 s wait ran out)."""
    res = replay_bag(session_bag, ["stopper"], param_overrides={
        "stopper": {"wait_for_subscribers": {"/safety/state": 3, "/diagnostics": 3}}})
    assert res.recorded_events == res.replayed_events, "\n".join(res.event_diff())


def test_replay_plays_at_send_times_so_a_stalled_recorder_fakes_no_dropout(tmp_path: Path) -> None:
    """A recorder whose own thread waited (a chunk close, a busy machine) stamps the messages behind it late:
    its receive times jump by the stall while the send times stay on the 1 ms grid. Seen in default dds
    sessions' bags on a slow VM (receive-time gaps of 40 ms to 3 s): a replay on the receive times saw a
    sensor dropout and deployed on ``sensor_timeout``, which the live stopper (which got every sample one
    transport delay after it was sent) never did. Played at the send times, the replay decides as the
    session did."""
    from wingtunnel.bags.replay import play_time_ns

    stall = (600_000_000, 900_000_000)  # nothing logged from 0.6 s to 0.9 s, then the backlog at once

    def receive_time(sent: int) -> int:
        return stall[1] + (sent - stall[0]) // 1000 if stall[0] <= sent < stall[1] else sent

    bag = tmp_path / "stalled"
    mini_stopper_session(bag, step_at_ms=10_000, duration_ms=2000, receive_time=receive_time)
    msgs = list(BagReader(bag).messages(["/wing/laser/tip_le"]))
    logs = sorted(m.log_time_ns for m in msgs)
    assert max(b - a for a, b in itertools.pairwise(logs)) >= 290_000_000  # the bag does hold the stall
    assert [play_time_ns(m) for m in msgs] == [m.publish_time_ns for m in msgs]
    res = replay_bag(bag, ["stopper"])
    assert res.recorded_events == [], res.recorded_events  # the live stopper never deployed
    assert res.replayed_events == [], "\n".join(res.event_diff())


def test_every_recorded_command_is_compared_also_where_commands_share_a_stamp(tmp_path: Path) -> None:
    """A flutter session without stopper: the lasers go out of range, their readings are rejected and the
    controller's commands keep the stamp of its newest accepted sample. The replay paired commands by stamp
    alone, so those collapsed and were never compared (82 of 999 in review): a difference among them could
    not show. Paired by (stamp, occurrence), every one is compared."""
    from wingtunnel.bags.replay import _compare_stream
    from wingtunnel.config.session import load_session
    from wingtunnel.nodes import messages as mk
    from wingtunnel.nodes.session_run import run_session

    bag = tmp_path / "nostop"
    cfg = load_session(None, {"duration_s": 2.0, "airspeed": {"kind": "constant", "airspeed_m_s": 57.0},
                              "controller": {"enabled": False}, "stopper": {"enabled": False},
                              "bag": {"enabled": True, "dir": str(bag)}})
    run_session(cfg, "inproc")
    stamps = [(m.msg.header.stamp.sec, m.msg.header.stamp.nanosec)
              for m in BagReader(bag).messages(["/wing/command"])]
    assert len(set(stamps)) < len(stamps)  # the case: commands that share a stamp
    stream = replay_bag(bag, ["controller"]).streams["/wing/command"]
    assert stream["recorded"] == stream["replayed"] == stream["paired"] == len(stamps)
    assert stream["identical"]

    # two commands with one stamp, the first of them different: a difference, found
    def cmd(t_ns: int, v: float) -> tuple[int, object]:
        return t_ns, mk.joint_state(1_000_000, ["piezo_inboard"], [v])

    res = _compare_stream([cmd(1, 1.0), cmd(2, 2.0)], [cmd(1, 5.0), cmd(2, 2.0)])
    assert res["paired"] == 2 and not res["identical"] and res["max_abs_diff"] == pytest.approx(4.0)


def test_a_bag_without_any_input_of_the_replayed_node_is_a_one_line_error(tmp_path: Path) -> None:
    """Replaying a bag that has none of the stopper's inputs printed empty inputs and "identical: yes" with
    exit status 0 (review): nothing had been compared. A declared but empty input topic is no input either."""
    from wingtunnel.bags.writer import BagWriter
    from wingtunnel.nodes import messages as mk

    bag = tmp_path / "no_inputs"
    with BagWriter(bag) as w:
        w.add_topic("/wing/laser/tip_le", "sensor_msgs/msg/Range")  # declared, no message
        for k in range(100):
            w.write("/wing/true_state", mk.joint_state(k * 10**6, ["q0"], [0.0]), k * 10**6,
                    typename="sensor_msgs/msg/JointState")
    out = subprocess.run([sys.executable, "-m", "wingtunnel", "replay", str(bag), "--fast"],
                         capture_output=True, text=True)
    assert out.returncode == 2, (out.stdout, out.stderr)
    assert "identical" not in out.stdout and "Traceback" not in out.stderr
    lines = [ln for ln in out.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "nothing to replay" in lines[0] and "/wing/laser/tip_le" in lines[0]


def test_a_bag_without_the_nodes_parameters_says_the_replay_used_defaults(tmp_path: Path) -> None:
    """A bag with no parameters record (another recorder's, or a copy that dropped MCAP metadata) replays
    the node with its defaults. A difference then says nothing about the logic, and the text must say so:
    it said only ``parameters from defaults`` and then ``identical: NO``."""
    bag = tmp_path / "no_params"
    # persistence 10 recorded (deploy at 1.209 s); the node's default is another (the deploy moves)
    mini_stopper_session(bag, step_at_ms=300, duration_ms=500, stopper={"persistence_samples": 10},
                         record_parameters=False)
    out = subprocess.run([sys.executable, "-m", "wingtunnel", "replay", str(bag), "--fast"],
                         capture_output=True, text=True)
    assert out.returncode == 1, out.stderr
    assert "stopper: parameters from defaults" in out.stdout
    warning = [ln for ln in out.stdout.splitlines() if "warning:" in ln]
    assert len(warning) == 1 and "no parameters of stopper" in warning[0] and "--param" in warning[0]
    # with the recorded parameters there is no warning
    ok = tmp_path / "with_params"
    mini_stopper_session(ok, step_at_ms=300, duration_ms=500, stopper={"persistence_samples": 10})
    out = subprocess.run([sys.executable, "-m", "wingtunnel", "replay", str(ok), "--fast"],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert "warning:" not in out.stdout and "identical: yes" in out.stdout
