"""Property tests of the log format (hypothesis): lossless round trip; fuzzed input never
crashes with a traceback (readers raise InputError, validate_file returns problems)."""

from __future__ import annotations

import string

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rsea_design.cli import main
from rsea_design.errors import InputError
from rsea_design.io import Log, read_frf, read_log, write_log
from rsea_design.validate import validate_file

SETTINGS = settings(max_examples=60, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])

names = st.from_regex(r"[A-Za-z_][A-Za-z0-9_]{0,11}", fullmatch=True)
# metadata: any printable text (no surrogates), keys without ':'; read back stripped
meta_text = st.text(st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00"),
                    max_size=30)
meta_keys = (meta_text.map(lambda s: s.replace(":", "").strip())
             .filter(lambda k: len(k.splitlines()) == 1))
meta_vals = meta_text.map(str.strip)
floats = st.floats(allow_nan=True, allow_infinity=True, width=64)


@st.composite
def logs(draw):
    cols = draw(st.lists(names, min_size=1, max_size=5, unique=True))
    n = draw(st.integers(0, 12))
    data = {c: np.array(draw(st.lists(floats, min_size=n, max_size=n))) for c in cols}
    meta = draw(st.dictionaries(meta_keys, meta_vals, max_size=4))
    return Log(data, meta)


@SETTINGS
@given(log=logs())
def test_write_read_round_trip(tmp_path, log):
    path = write_log(tmp_path / "rt.csv", log)
    back = read_log(path, validate=False)
    expected = [c for c in log.columns]
    if "t" in expected:  # the writer puts t first
        expected.remove("t")
        expected.insert(0, "t")
    assert list(back.columns) == expected
    for c in log.columns:
        # repr() of a float64 is exact: bit-for-bit equal, NaN in the same places
        np.testing.assert_array_equal(back.columns[c], log.columns[c])
    # metadata values lose line breaks (written as spaces), otherwise unchanged
    want = {k: " ".join(v.splitlines()).strip() for k, v in log.metadata.items()}
    assert dict(back.metadata) == want


def test_round_trip_example_metadata_with_line_separators(tmp_path):
    # U+2028 and \r are line breaks for str.splitlines: the writer must not split the line
    log = Log({"t": np.arange(3.0)}, {"note": "a\rb\u2028c", "k": "v"})
    back = read_log(write_log(tmp_path / "m.csv", log), validate=False)
    assert back.metadata == {"note": "a b c", "k": "v"}


def test_writer_rejects_nul_in_metadata(tmp_path):
    with pytest.raises(InputError, match="NUL characters"):
        write_log(tmp_path / "x.csv", Log({"t": np.zeros(2)}, {"k": "a\x00b"}))


@pytest.mark.parametrize("bad", ["a,b", "x\ny", " t", "#c", ""])
def test_writer_rejects_column_names_that_do_not_round_trip(tmp_path, bad):
    with pytest.raises(InputError, match="column name"):
        write_log(tmp_path / "x.csv", Log({bad: np.zeros(2)}))


csv_alphabet = string.digits + ",.-+eE#: \n\tnaifNAIF_tw"


@SETTINGS
@given(text=st.one_of(st.text(csv_alphabet, max_size=200),
                      st.text(max_size=200),
                      st.binary(max_size=200).map(lambda b: b.decode("latin-1"))))
def test_fuzzed_text_never_crashes(tmp_path, text):
    for suffix in (".csv", ".mat", ".txt"):
        p = tmp_path / f"fuzz{suffix}"
        p.write_bytes(text.encode("utf-8", "surrogatepass"))
        report = validate_file(p)  # must not raise
        assert all(isinstance(m, str) and str(p) in m for m in report.problems)
        for reader in (read_log, read_frf):
            try:
                reader(p)
            except InputError as err:
                assert str(p) in str(err)


@SETTINGS
@given(text=st.text(csv_alphabet, max_size=120))
def test_fuzzed_cli_exit_code(tmp_path, capsys, text):
    p = tmp_path / "f.csv"
    p.write_text(text)
    code = main(["validate", str(p)])
    out = capsys.readouterr()
    assert code in (0, 2)
    assert (code == 0) == (validate_file(p).problems == ())
    assert "Traceback" not in out.err
