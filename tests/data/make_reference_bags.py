"""Make the reference bags of the stopper replay tests (``tests/bags/test_reference_bags.py``).

Each scenario is a real inproc session — the built-in default session with a few overrides, the real
plant_sim / controller / stopper nodes with the parameters of
:func:`wingtunnel.config.session.node_parameters`, created in the order of ``wingtunnel.nodes.session_run``
(recorder, plant_sim, controller, stopper) — recorded by :class:`wingtunnel.bags.BagRecorder` with only the
topics replay needs (laser readings, airspeed, stopper state, controller commands, diagnostics, and the
stopper's outputs), so that each bag stays well under 1 MB.

Scenarios
---------
flutter_onset_controller_off
    Above the open-loop flutter speed with the controller off (56 m/s: above the stowed flutter speed, below
    the airspeed trigger's 1.05 x it): after a 1-cosine gust the flutter mode grows from the start of the run,
    before the growth trigger's baseline has any history, so the displacement limit deploys (with
    ``growth.ratio_during_warmup: false`` the growth trigger would, at about 3 mm: tests/bags).
gusts_subcritical
    Below the flutter speed, Dryden gusts, controller on: no deployment.
controller_failure
    Above the open-loop flutter speed with the controller on; the controller node is killed at
    ``fail_at_s`` (destroyed, no more commands): the controller watchdog deploys the stopper.

For each scenario ``<name>/`` (the bag) and ``<name>.expected.json`` (the scenario, the stopper's recorded
deploy decisions and all its events) are written. Run from the repository root::

    .venv/bin/python tests/data/make_reference_bags.py            # all scenarios into tests/data
    .venv/bin/python tests/data/make_reference_bags.py --only gusts_subcritical

Re-run it (and commit the result) when the safety logic changes on purpose; the replay tests fail with a
diff of the deploy events until then.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path
from typing import Any

from wingtunnel.bags.reader import BagReader
from wingtunnel.bags.recorder import BagRecorder
from wingtunnel.bags.replay import extract_events
from wingtunnel.config.session import load_session, node_parameters
from wingtunnel.msgs.topics import all_topics
from wingtunnel.nodes.session_run import model_sensor_names

HERE = Path(__file__).resolve().parent
MAX_BAG_BYTES = 600_000
RECORDED_EXCLUDE = {"/clock", "/tunnel/gust", "/wing/actuators", "/wing/true_state"}

SCENARIOS: dict[str, dict[str, Any]] = {
    "flutter_onset_controller_off": {
        "doc": "controller off above the open-loop flutter speed, diverging from the start: limit deploy",
        "session": {"duration_s": 3.0, "airspeed": {"kind": "constant", "airspeed_m_s": 56.0},
                    "gust": {"type": "one-minus-cosine", "amplitude_rad": 0.0005, "duration_s": 0.1,
                             "start_s": 0.1},
                    "controller": {"enabled": False}, "seed": 3},
        "expect_deploy": True,
    },
    "gusts_subcritical": {
        "doc": "Dryden gusts below the flutter speed, controller on: no deployment",
        "session": {"duration_s": 2.0, "airspeed": {"kind": "constant", "airspeed_m_s": 40.0},
                    "gust": {"type": "dryden"}, "seed": 5},
        "expect_deploy": False,
    },
    "controller_failure": {
        "doc": "controller on above the open-loop flutter speed, killed at fail_at_s: watchdog deploy",
        "session": {"duration_s": 3.0, "airspeed": {"kind": "constant", "airspeed_m_s": 56.0},
                    "gust": {"type": "one-minus-cosine", "amplitude_rad": 0.0005, "duration_s": 0.1,
                             "start_s": 0.1, "period_s": 0.4},
                    "seed": 7},
        "fail_at_s": 1.0,
        "expect_deploy": True,
    },
}


def run_scenario(name: str, spec: dict[str, Any], out_dir: Path) -> dict[str, Any]:
    """Run one scenario session into ``out_dir/name`` and return its expected-decisions record."""
    from wingtunnel.nodes import controller, plant_sim, stopper
    from wingtunnel.transport.inproc import InprocBackend

    overrides = dict(spec["session"])
    overrides["bag"] = {"enabled": False}
    cfg = load_session(None, overrides)
    sensors = model_sensor_names(cfg)
    params = node_parameters(cfg, sensors)
    params["controller"]["sensors"] = [] if params["controller"]["compensator"] != "lqg" else sensors
    params["plant_sim"]["publish_clock"] = True
    bag = out_dir / name
    if bag.exists():
        shutil.rmtree(bag)
    topics = [t for t in all_topics(tuple(sensors)) if t.name not in RECORDED_EXCLUDE]

    be = InprocBackend()
    # size-bounded chunks only (no wall-clock bound): re-making an unchanged scenario gives the same bytes
    rec = BagRecorder(be, bag, topics, chunk_interval_s=1e9)
    rec.set_session_info({"scenario": name, "session_overrides": json.dumps(spec["session"], sort_keys=True)})
    objs: dict[str, Any] = {}
    nodes: dict[str, Any] = {}
    for node_name, mod in (("plant_sim", plant_sim), ("controller", controller), ("stopper", stopper)):
        node = be.create_node(mod.NODE_NAME, parameters=params[node_name])
        values = node.declare_parameters(mod.PARAMETERS)
        rec.set_node_parameters(mod.NODE_NAME, values)
        objs[node_name] = mod.setup(node, values)
        nodes[node_name] = node
    end_ns = round(cfg["duration_s"] * 1e9)
    fail_ns = None if spec.get("fail_at_s") is None else round(spec["fail_at_s"] * 1e9)
    try:
        if fail_ns is not None:
            be.spin(fail_ns)
            objs.pop("controller").close()
            nodes["controller"].destroy_node()
        be.spin(end_ns)
    finally:
        summaries = {k: o.close() for k, o in objs.items()}
        rows = rec.close()
        be.shutdown()

    reader = BagReader(bag)
    msgs = [(m.topic, m.log_time_ns, m.msg) for m in reader.messages(
        ["/stopper/command", "/safety/state", "/tunnel/speed_request"])]
    events = extract_events(msgs, "stopper")
    deploys = [e for e in events if e.kind in ("deploy", "retract")]
    size = sum(p.stat().st_size for p in bag.iterdir())
    record = {
        "scenario": name,
        "doc": spec["doc"],
        "session_overrides": spec["session"],
        "fail_controller_at_s": spec.get("fail_at_s"),
        "deploy_events": [e.as_dict() for e in deploys],
        "events": [e.as_dict() for e in events],
        "stopper_summary": {k: summaries.get("stopper", {}).get(k)
                            for k in ("deployed", "cause", "deploy_t_ns")},
        "recorded_counts": {r.topic: r.recorded for r in rows},
        "bag_bytes": size,
    }
    if bool(deploys) != spec["expect_deploy"]:
        raise SystemExit(f"{name}: expected deploy={spec['expect_deploy']}, the session gave {deploys}")
    if fail_ns is not None and deploys and deploys[0].t_ns <= fail_ns:
        raise SystemExit(f"{name}: deploy at {deploys[0].t_s} s is not after the controller failure")
    if size > MAX_BAG_BYTES:
        raise SystemExit(f"{name}: bag is {size} bytes (> {MAX_BAG_BYTES}); shorten the scenario")
    (out_dir / f"{name}.expected.json").write_text(json.dumps(record, indent=2) + "\n", encoding="utf-8")
    return record


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=HERE, help="output directory (default: tests/data)")
    p.add_argument("--only", choices=sorted(SCENARIOS), action="append", help="scenario(s) to make")
    args = p.parse_args(argv)
    for name in args.only or list(SCENARIOS):
        rec = run_scenario(name, SCENARIOS[name], args.out)
        d = rec["deploy_events"]
        print(f"{name}: {rec['bag_bytes'] / 1000:.0f} kB, deploy "
              + (", ".join(f"{e['kind']} at {e['t_s']:.4f} s ({e['cause']})" for e in d) if d else "none"),
              file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
