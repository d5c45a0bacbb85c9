"""Result JSON round trip and parameter-set loading."""

import dataclasses
import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from rsea_design.errors import ConfigError
from rsea_design.params import available_params, load_params
from rsea_design.results import Result


@dataclasses.dataclass(frozen=True)
class _Inner(Result):
    z: complex
    name: str


@dataclasses.dataclass(frozen=True)
class _Outer(Result):
    x_Nm: float
    xs: tuple[float, ...]
    inner: _Inner
    opt: float | None = None
    table: dict[str, float] = dataclasses.field(default_factory=dict)


@given(x=st.floats(allow_nan=False), xs=st.lists(st.floats(allow_nan=False), max_size=5),
       re=st.floats(allow_nan=False, allow_infinity=False), name=st.text(max_size=10))
def test_result_round_trip(x, xs, re, name):
    r = _Outer(x, tuple(xs), _Inner(complex(re, -1.0), name), None, {"a": 1.0})
    assert _Outer.from_json(r.to_json()) == r


def test_result_nan_round_trip_and_standard_json():
    r = _Outer(math.nan, (), _Inner(0j, ""))
    text = r.to_json()
    assert "NaN" not in text
    assert math.isnan(_Outer.from_json(text).x_Nm)


def test_result_unknown_key_is_error():
    with pytest.raises(ValueError, match="unknown keys"):
        _Inner.from_dict({"z": {"re": 0, "im": 0}, "name": "a", "zz": 1})


@pytest.mark.parametrize("name", available_params())
def test_param_sets_load_and_round_trip(name):
    p = load_params(name)
    assert type(p).from_json(p.to_json()) == p
    for f, s in p.sources.items():
        assert s.source or s.assumed, f


def test_unknown_param_set_suggests():
    with pytest.raises(ConfigError, match="did you mean 'bae2011_rsea'"):
        load_params("bae2011_rse")


def test_param_file_errors(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("name: x\nmodel: rsea\nvalues:\n  friction_a1_Nmm: {value: 1, unit: N m, source: s}\n")
    with pytest.raises(ConfigError, match=r"values.friction_a1_Nmm: unknown parameter \(did you mean 'friction_a1_Nm'"):
        load_params(f)


def test_nan_is_json_null_and_earlier_nan_strings_still_read():
    # issue 26: JSON values were the string "nan"; NaN is written as null now (infinities stay
    # the strings "inf"/"-inf", which JSON has no literal for), and a file of before reads back
    import dataclasses as _dc
    import json as _json
    import math as _math

    from rsea_design.results import Result as _Result

    @_dc.dataclass(frozen=True)
    class _Fit(_Result):
        r2: float
        band: tuple[float, ...]
        note: float | None = None

    f = _Fit(float("nan"), (1.0, float("inf"), float("nan")))
    text = f.to_json()
    assert '"nan"' not in text and _json.loads(text) == {"r2": None, "band": [1.0, "inf", None],
                                                         "note": None}
    back = _Fit.from_json(text)
    assert _math.isnan(back.r2) and back.band[1] == _math.inf and _math.isnan(back.band[2])
    old = _Fit.from_dict({"r2": "nan", "band": ["nan"], "note": None})
    assert _math.isnan(old.r2) and _math.isnan(old.band[0]) and old.note is None
