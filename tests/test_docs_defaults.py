"""The docs' parameter tables say what the code does: their defaults and accepted ranges are the schemas'."""

from __future__ import annotations

import argparse
import re
from pathlib import Path

import pytest

from wingtunnel.config.schema import REQUIRED, Field

DOCS = Path(__file__).resolve().parents[1] / "docs"
README = DOCS.parent / "README.md"


def _table(doc: str, header: str, after: str | None = None) -> list[list[str]]:
    """The cells of the markdown table with ``header`` (the first one after the line starting ``after``)."""
    lines = (DOCS / doc).read_text(encoding="utf-8").splitlines()
    start = 0 if after is None else next(n for n, line in enumerate(lines) if line.startswith(after))
    i = lines.index(header, start)
    rows = []
    for line in lines[i + 2:]:
        if not line.startswith("|"):
            break
        rows.append([c.strip() for c in line.strip("|").split("|")])
    assert rows, f"{doc}: no rows under {header!r}"
    return rows


def _field(fields: tuple[Field, ...], path: str) -> Field:
    head, _, rest = path.partition(".")
    f = next(f for f in fields if f.name == head.removesuffix("[]"))
    return _field(tuple(f.fields or ()), rest) if rest else f


def test_model_notes_wing_table_has_the_schema_defaults() -> None:
    """docs/model-notes.md gave flap.servo.limit_rad's default as 0.0872665 (5 deg); the schema, the built-in
    wing YAMLs and docs/control.md have sec. 5.5's 1 deg (review)."""
    from wingtunnel.model.wing import WING_SCHEMA

    rows = _table("model-notes.md", "| key | accepted | default | meaning |")
    checked = 0
    for key, accepted, default, _ in rows:
        f = _field(WING_SCHEMA, key.strip("`"))
        assert accepted == f.range_text(), key
        if isinstance(f.default, int | float) and not isinstance(f.default, bool):
            assert default == f"{f.default:g}", key
            checked += 1
    assert checked > 20
    limit = next(r for r in rows if r[0] == "`flap.servo.limit_rad`")  # +/- 1 deg as the YAMLs write it
    assert float(limit[2]) == pytest.approx(0.017453, rel=1e-4)


RUNTIME_HEADER = "| parameter | type | default | accepted | meaning |"
PLANT_TABLES = (("#### plant_sim", ""), ("`plant` section:", "plant."))
OVERRIDES = ("piezo_limit_v", "piezo_slew_v_s", "flap_limit_rad", "flap_rate_rad_s")


@pytest.mark.parametrize(("after", "prefix"), PLANT_TABLES)
def test_runtime_plant_tables_have_the_schema_defaults(after: str, prefix: str) -> None:
    """docs/runtime.md gave the plant's actuator overrides defaults (piezo slew 40000 V/s, flap rate 1.047
    rad/s, ...); the node's are null: the model's limits (review)."""
    from wingtunnel.config.session import PLANT_FIELDS
    from wingtunnel.nodes.plant_sim import PARAMETERS

    by_name = {f.name: f for f in (PLANT_FIELDS if prefix else PARAMETERS)}
    for key, _, default, accepted, _ in _table("runtime.md", RUNTIME_HEADER, after):
        f = by_name[key.strip("`").removeprefix(prefix)]
        assert accepted == f.range_text(), key
        if f.kind != "dict":
            assert default == f"`{f.default!r}`", key
    assert all(by_name[k].default is None for k in OVERRIDES)


def test_runtime_plant_overrides_say_what_null_applies() -> None:
    """What the plant applies without the overrides (sim.actuators.model_actuator_specs), in the tables."""
    from wingtunnel.model.registry import load_model
    from wingtunnel.sim.actuators import model_actuator_specs

    specs = {s.name: s for s in model_actuator_specs(load_model("wing-baseline").state_space(20.0), {})}
    assert specs["piezo_inboard"].rate_limit_per_s == 2e5 and specs["flap"].rate_limit_per_s == 3.49
    assert specs["piezo_inboard"].limit == 200.0 and specs["flap"].limit == pytest.approx(0.017453, rel=1e-4)
    for after, prefix in PLANT_TABLES:
        rows = _table("runtime.md", RUNTIME_HEADER, after)
        meaning = {r[0].strip("`").removeprefix(prefix): r[4] for r in rows}
        assert "2·10⁵ V/s" in meaning["piezo_slew_v_s"] and "3.49 rad/s" in meaning["flap_rate_rad_s"]
        assert "200 V" in meaning["piezo_limit_v"] and "1 deg" in meaning["flap_limit_rad"]


def _runtime_tables() -> list[tuple[str, str, tuple[Field, ...]]]:
    """docs/runtime.md's parameter tables: (the line they follow, their rows' key prefix, their schema)."""
    from wingtunnel.config.session import SESSION_SCHEMA
    from wingtunnel.nodes import controller, plant_sim, stopper

    sections = {f.name: f.fields or () for f in SESSION_SCHEMA if f.kind == "dict"}
    sensors = next(f.fields or () for f in SESSION_SCHEMA if f.name == "sensors")
    return [
        ("#### plant_sim", "", plant_sim.PARAMETERS),
        ("#### controller", "", controller.PARAMETERS),
        ("#### stopper", "", stopper.PARAMETERS),
        ("#### session file", "", SESSION_SCHEMA),
        ("`sensors` section:", "sensors.", sensors),
        *((f"`{name}` section", f"{name}.", fields) for name, fields in sections.items()),
    ]


#: Keys whose type and accepted range the docs say by hand, beyond the schema's generic text (which is
#: asserted, so that a range the code gains shows up here).
HAND_WRITTEN = {
    "rho": ("any", "a value", "str or float", "`'auto'` or a number > 0 (also as a string)"),
    "logic": ("str", "a string", "str", "a string ('supervisor')"),
    "steps": ("list", "a list of anys", "list",
              "a list of [t_s, airspeed_m_s]: t_s >= 0 ascending, airspeed_m_s >= 0 and <= 200"),
    "keystore": ("str", "a string", "str", "a keystore directory (dds or rclpy backend, not inproc)"),
}


def _default_text(f: Field) -> str:
    if f.default is REQUIRED:
        return "`REQUIRED`"
    if f.kind == "dict" and f.fields is not None and f.default is None:
        return "`'(section)'`"
    return f"`{f.default!r}`"


RUNTIME_TABLES = _runtime_tables()


@pytest.mark.parametrize(
    ("after", "prefix", "fields"),
    RUNTIME_TABLES,
    ids=[t[0].strip("#` ").split("`")[0] for t in RUNTIME_TABLES],
)
def test_runtime_tables_are_the_schemas(after: str, prefix: str, fields: tuple[Field, ...]) -> None:
    """Every docs/runtime.md parameter table has a row per schema key, each with the key's type, default and
    accepted range. Before this test the session tables lacked gust.bandwidth_hz, the controller's
    phase_lock, the stopper's sensor_period_ns / stopper_travel_time_s and the session's security and
    suppression sections, and wrote '' defaults as "" (review)."""
    by_name = {f.name: f for f in fields}
    rows = _table("runtime.md", RUNTIME_HEADER, after)
    keys = [r[0].strip("`").removeprefix(prefix) for r in rows]
    assert sorted(keys) == sorted(by_name), after
    for key, (_, kind, default, accepted, _) in zip(keys, rows, strict=True):
        f = by_name[key]
        code_kind = f.kind if isinstance(f.kind, str) else f.kind.__name__
        if key in HAND_WRITTEN:
            assert (code_kind, f.range_text()) == HAND_WRITTEN[key][:2], key
            assert (kind, accepted) == HAND_WRITTEN[key][2:], key
        else:
            assert (kind, accepted) == (code_kind, f.range_text()), key
        assert default == _default_text(f), key


def test_runtime_meanings_follow_the_code() -> None:
    """docs/runtime.md called gust.rms_rad a white-noise intensity sqrt(W) (rad^2 s) where the plant draws
    N(0, rms_rad^2) samples (sim.gust.WhiteNoiseGust), and put a bag without a dir in sessions/<timestamp>
    where the session runner uses bags/<YYYYmmdd-HHMMSS>, and accepted a keystore on rclpy only where dds
    takes one too (review)."""
    import inspect

    from wingtunnel.nodes import session_run
    from wingtunnel.sim.gust import WhiteNoiseGust

    gust = {r[0]: r[4] for r in _table("runtime.md", RUNTIME_HEADER, "`gust` section")}
    assert "RMS" in gust["`gust.rms_rad`"] and "sqrt(W)" not in gust["`gust.rms_rad`"]
    assert "standard_normal(4096) * self.rms_rad" in inspect.getsource(WhiteNoiseGust)
    bag = {r[0]: r[4] for r in _table("runtime.md", RUNTIME_HEADER, "`bag` section")}
    assert "bags/<YYYYmmdd-HHMMSS>" in bag["`bag.dir`"]
    assert 'Path("bags") / time.strftime("%Y%m%d-%H%M%S")' in inspect.getsource(session_run)
    # a secure session runs on dds (since issue 15's binding) as on rclpy; only inproc is refused
    keystore = {r[0]: r[3] for r in _table("runtime.md", RUNTIME_HEADER, "`security` section")}
    assert "rclpy backend only" not in keystore["`security.keystore`"]
    assert "a secure session needs the dds or rclpy backend" in inspect.getsource(session_run)


def _subparsers(p: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for a in p._actions:
        if isinstance(a, argparse._SubParsersAction):
            return dict(a.choices)
    return {}


def _code(text: str) -> list[tuple[int, str]]:
    """(line, text) of the code in markdown ``text``: fenced blocks' commands (lines continued by a backslash
    or by an indented line of options joined) and inline code spans (also across line breaks)."""
    out: list[tuple[int, str]] = []
    prose: list[tuple[int, str]] = []
    fence = False
    joins = False  # the fence line before this one is in out[-1]
    for n, line in enumerate(text.splitlines(), 1):
        if line.lstrip().startswith("```"):
            fence, joins = not fence, False
            continue
        if not fence:
            prose.append((n, line))
            continue
        cmd = line.rstrip().removesuffix("\\")
        if joins and (out[-1][1].endswith(" ") or (line[:1] == " " and line.lstrip()[:1] in "[-")):
            out[-1] = (out[-1][0], out[-1][1] + " " + cmd)
        else:
            out.append((n, cmd))
        if line.rstrip().endswith("\\"):
            out[-1] = (out[-1][0], out[-1][1] + " ")
        joins = True
    joined = "\n".join(line for _, line in prose)
    for m in re.finditer(r"(`+)(.+?)\1", joined, re.S):
        out.append((prose[joined.count("\n", 0, m.start())][0], m.group(2).replace("\n", " ")))
    return out


COMMAND = re.compile(r"(?:(?<![\w/.-])(?:\.venv/bin/)?wingtunnel|(?<![\w$])\$W)\s+([a-z][\w-]*)"
                     r"((?:\s+(?![|;&#]|ros2\b)\S+)*)")
"""``wingtunnel CMD ...``, also as README's ``$W CMD`` (``W=.venv/bin/wingtunnel``) and as
``.venv/bin/wingtunnel``."""


def _doc_options() -> list[tuple[str, str, str, str]]:
    """(where, command, subcommand, option) of every ``wingtunnel <cmd> ... --opt`` in README.md and docs."""
    return [o[:4] for o in _doc_options_with_values()]


def _doc_options_with_values() -> list[tuple[str, str, str, str, str]]:
    """As :func:`_doc_options`, each with the token after the option (``--opt=value``'s value; "" if none)."""
    found = []
    for path in (README, *sorted(DOCS.glob("*.md"))):
        for n, code in _code(path.read_text(encoding="utf-8")):
            for m in COMMAND.finditer(code):
                if re.search(r"ros2\s+(run|launch|pkg)\s*$", code[:m.start()]):
                    continue  # the ROS 2 package, not the command line
                toks = m.group(2).split()
                # the action of bag / security (or a positional, which no subparser has)
                sub = toks[0] if toks and re.fullmatch(r"[a-z][\w-]*", toks[0]) else ""
                for j, tok in enumerate(toks):
                    tok = tok.lstrip("[(")
                    if tok.startswith("#"):
                        break
                    if tok.startswith("--"):
                        opt, eq, val = tok.partition("=")
                        opt = opt.rstrip(",.)`]|")
                        if not eq:
                            val = toks[j + 1] if j + 1 < len(toks) else ""
                        found.append((f"{path.name}:{n}", m.group(1), sub, opt, val.rstrip(",.)`]|")))
    return found


def test_doc_command_options_exist() -> None:
    """Every option a ``wingtunnel <cmd>`` example in README.md or docs/*.md gives is one of that command's
    (its subcommand's, for ``bag`` and ``security``), spelled out in full, as the parsers are built."""
    from wingtunnel.cli.main import build_parser

    commands = _subparsers(build_parser())
    found = _doc_options()
    assert len(found) > 80 and {c for _, c, _, _ in found} >= {"session", "design", "bench", "safety-batch"}
    bad = []
    for where, cmd, sub, opt in found:
        parser = commands.get(cmd)
        if parser is None:
            bad.append(f"{where}: no command {cmd!r}")
            continue
        parser = _subparsers(parser).get(sub, parser)
        if opt not in parser._option_string_actions:
            bad.append(f"{where}: wingtunnel {cmd}{' ' + sub if sub else ''} has no {opt}")
    assert not bad, "\n".join(bad)


def test_doc_commands_are_commands() -> None:
    """The check above sees the commands (a ``wingtunnel foo`` no parser has is refused too)."""
    from wingtunnel.cli.main import build_parser

    commands = _subparsers(build_parser())
    names = {c for path in (README, *DOCS.glob("*.md")) for _, code in _code(path.read_text(encoding="utf-8"))
             for c in (m.group(1) for m in COMMAND.finditer(code))}
    assert names and not names - set(commands), names - set(commands)


def test_runtime_topic_table_subscribers_are_the_nodes_subscriptions() -> None:
    """docs/runtime.md's topic table left the stopper out of /wing/command, /tunnel/airspeed, /stopper/state
    and /diagnostics, which it reads (review); its column is now checked against ``SUBSCRIBES``, which
    tests/bench/test_dds_floor.py checks against the nodes' own subscriptions."""
    from wingtunnel.msgs.topics import SUBSCRIBES, TOPICS

    rows = _table("runtime.md", "| topic | type | rate | QoS | publisher | subscribers | content |")
    seen = set()
    for row in rows:
        topic, subs = row[0].strip("`"), row[5]
        if "(service)" in topic or topic == "/clock":  # /clock: every node on simulated time, via its backend
            continue
        laser = topic == "/wing/laser/{sensor}"
        spec = "lasers" if laser else topic
        nodes = {n for n, topics in SUBSCRIBES.items() if n != "recorder"
                 and (spec in topics or (laser and "monitored_lasers" in topics))}
        listed = {s.split("(")[0].strip() for s in subs.split(",")}
        assert listed == (nodes or {"recorder"}), (topic, subs, nodes)
        seen.add("/wing/laser/" if laser else topic)
    assert {t for t in TOPICS if not t.startswith("/wing/laser/") and t != "/clock"} <= seen


def test_doc_option_values_are_among_the_options_choices() -> None:
    """A value a doc example gives an option with fixed choices is one of them: README said ``--backend``
    takes ``auto`` in its help while the parser refused it (review). Placeholders (``N``, ``DIR``, ``<x>``)
    are not values."""
    from wingtunnel.cli.main import build_parser

    commands = _subparsers(build_parser())
    checked, bad = 0, []
    for where, cmd, sub, opt, val in _doc_options_with_values():
        parser = commands.get(cmd)
        if parser is None:
            continue
        action = _subparsers(parser).get(sub, parser)._option_string_actions.get(opt)
        if action is None or not action.choices or not val or val.startswith(("-", "<", "{", "$", "#")) \
                or val.isupper():
            continue
        checked += 1
        if not set(val.split("|")) <= set(action.choices):  # "stowed|deployed": each alternative
            bad.append(f"{where}: wingtunnel {cmd} {opt} {val}: not one of {sorted(action.choices)}")
    assert checked > 10 and not bad, "\n".join(bad) or checked
