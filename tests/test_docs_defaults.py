"""The docs' parameter tables say what the code does: their defaults and accepted ranges are the schemas'."""

from __future__ import annotations

from pathlib import Path

import pytest

from wingtunnel.config.schema import Field

DOCS = Path(__file__).resolve().parents[1] / "docs"


def _table(doc: str, header: str, after: str | None = None) -> list[list[str]]:
    """The cells of the markdown table with ``header`` (the first one after the line ``after``)."""
    lines = (DOCS / doc).read_text(encoding="utf-8").splitlines()
    i = lines.index(header, 0 if after is None else lines.index(after))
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
