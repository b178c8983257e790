"""The configuration schema gives one-line errors naming the key and the accepted range."""

import math

import pytest

from wingtunnel.config.schema import Field, validate
from wingtunnel.errors import ConfigError

SCHEMA = (
    Field("semispan_m", float, gt=0.0),
    Field("taper", float, default=1.0, gt=0.0, le=1.0),
    Field("stopper", str, default="stowed", choices=("stowed", "deployed")),
    Field("modes", int, default=2, ge=1),
)


def test_defaults_filled_and_values_kept():
    out = validate({"semispan_m": 1.2}, SCHEMA)
    assert out == {"semispan_m": 1.2, "taper": 1.0, "stopper": "stowed", "modes": 2}


@pytest.mark.parametrize(
    ("data", "pattern"),
    [
        ({"semispan_m": -1.0}, r"^wing\.semispan_m: expected a number > 0, got -1\.0$"),
        ({"semispan_m": math.nan}, r"^wing\.semispan_m: .*NaN"),
        ({"semispan_m": True}, r"^wing\.semispan_m: expected a number"),
        ({"semispan_m": 1.0, "tapr": 0.5}, r"^wing\.tapr: unknown key \(did you mean 'taper'\?\)"),
        ({}, r"^wing\.semispan_m: missing required key"),
        ({"semispan_m": 1.0, "stopper": "deploy"}, r"^wing\.stopper: expected one of 'stowed', 'deployed'"),
        ({"semispan_m": 1.0, "modes": 1.5}, r"^wing\.modes: expected an integer"),
    ],
)
def test_errors_name_the_key(data, pattern):
    with pytest.raises(ConfigError, match=pattern) as info:
        validate(data, SCHEMA, "wing")
    assert "\n" not in str(info.value)


def test_yaml_reads_exponent_floats_without_a_dot(tmp_path):
    from wingtunnel.config.schema import load_yaml

    f = tmp_path / "c.yaml"
    f.write_text("ei: 9.77e6\ngj: 1e-3\nplain: 2.5\nname: e6\nn: 3\n")
    data = load_yaml(f)
    assert data == {"ei": 9.77e6, "gj": 1e-3, "plain": 2.5, "name": "e6", "n": 3}
    assert isinstance(data["ei"], float) and isinstance(data["n"], int)


def test_yaml_syntax_error_is_one_line(tmp_path):
    from wingtunnel.config.schema import load_yaml

    f = tmp_path / "bad.yaml"
    f.write_text("a: [1, 2\nb: 3\n")
    with pytest.raises(ConfigError, match=r"invalid YAML at line") as info:
        load_yaml(f)
    assert "\n" not in str(info.value)


def test_yaml_duplicate_key_is_a_one_line_error_naming_key_and_line(tmp_path):
    """PyYAML keeps the last of two equal keys silently: `dt_ns` given twice ran with the second (review)."""
    from wingtunnel.config.schema import load_yaml

    f = tmp_path / "dup.yaml"
    f.write_text("plant:\n  dt_ns: 500000\n  sensor_period_ns: 1000000\n  dt_ns: 250000\n")
    with pytest.raises(ConfigError, match=r"line 4.*duplicate key 'dt_ns' \(first given at line 2\)") as info:
        load_yaml(f)
    assert "\n" not in str(info.value)
    g = tmp_path / "merge.yaml"  # a '<<' merge overridden by the mapping's own key is not a duplicate
    g.write_text("base: &b {x: 1, y: 2}\nd:\n  <<: *b\n  x: 5\n")
    assert load_yaml(g)["d"] == {"x": 5, "y": 2}
