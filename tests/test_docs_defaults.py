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
