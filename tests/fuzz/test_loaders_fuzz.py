"""Fuzz suite of the input loaders (issue 12): logs, FRFs, .mat, W JSON, TorqueController JSON.

Every input, however broken, gives exit 2 with one line per problem on stderr, or a
valid result; never a traceback (an unexpected exception fails the test, since the
CLI runs in-process) and never a hang (inputs are small; non-regular files are
refused before reading). Hypothesis runs few examples with no deadline, so the
suite stays within ``make test``'s budget (``RSEA_FUZZ_EXAMPLES=500`` searches longer).
"""

from __future__ import annotations

import json
import os
import uuid
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rsea_design.cli import main
from rsea_design.errors import RseaError
from rsea_design.io import read_frf, read_log
from rsea_design.validate import validate_file

DATA = Path(__file__).resolve().parents[1] / "io" / "data"
# RSEA_FUZZ_EXAMPLES=500 runs a longer, random (not derandomized) search
_N = int(os.environ.get("RSEA_FUZZ_EXAMPLES", "0"))
FUZZ = settings(max_examples=_N or 25, deadline=None, derandomize=not _N,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow])

CELLS = ["0", "1", "-2.5", "1e-3", "1e400", "nan", "inf", "-inf", "", " ", "abc", "1_000",
         "0x10", '"3"', "1,2", "١", "1e", ".", "+", "1e100", "1e101", "-0"]
NAMES = ["t", "tau_m", "theta_m", "theta_h", "tau_d", "tau_o", "omega_m", "i_m", "grf",
         "contact", "w", "re", "im", "mag_db", "phase_deg", "coherence", "tau_mm", "T",
         "time", "x", "", " t ", '"t"', "#t", "t\u202e", "tau_m_Nm"]
META = ["# input: tau_m", "# output: theta_m", "# period_samples: 4", "# period_samples: -1",
        "# period_samples: 1e9", "# amplitude_Nm: /../../../ESCAPED", "# dwell_w_rad_s: x",
        "# extra_columns: x", "#", "# : :", "# key: \u2028value", ""]
NEWLINES = ["\n", "\r\n", "\r", "\x0c", "\u2028"]


def _write(tmp_path: Path, data: bytes | str, suffix: str = ".csv") -> Path:
    f = tmp_path / f"f{uuid.uuid4().hex[:8]}{suffix}"
    f.write_bytes(data.encode("utf-8") if isinstance(data, str) else data)
    return f


def run_cli(capsys, argv) -> tuple[int, str]:
    """Run in-process; check the exit code and the stderr contract."""
    rc = main([str(a) for a in argv])
    err = capsys.readouterr().err
    assert rc in (0, 2), (rc, err)
    assert "Traceback" not in err
    if rc == 2:
        assert err.strip(), "exit 2 without a message"
        if argv[0] != "validate":
            assert err.count("\n") == 1, err
    return rc, err


@st.composite
def csv_texts(draw, n_rows=st.integers(0, 8)):
    names = draw(st.lists(st.sampled_from(NAMES), min_size=1, max_size=6))
    nl = draw(st.sampled_from(NEWLINES))
    meta = draw(st.lists(st.sampled_from(META), max_size=3))
    rows = []
    for k in range(draw(n_rows)):
        if draw(st.booleans()):
            rows.append(",".join(draw(st.sampled_from(CELLS)) for _ in names))
        else:  # a well-formed increasing row
            rows.append(",".join(f"{k * 1e-3 + 1e-3:.6g}" if n in ("t", "w") else "0.5"
                                 for n in names))
    text = nl.join([*meta, ",".join(names), *rows]) + draw(st.sampled_from(["", nl]))
    return text


@st.composite
def mutated_bytes(draw):
    base = draw(csv_texts()).encode("utf-8")
    for _ in range(draw(st.integers(0, 3))):
        pos = draw(st.integers(0, len(base)))
        junk = draw(st.sampled_from([b"\x00", b"\xff", b"\xef\xbb\xbf", b"\xc3", b"\r", b",",
                                     b"\n\n", b"#", b'"']))
        base = base[:pos] + junk + base[pos:]
    return base


def _valid_log_text(n=150) -> str:
    t = np.arange(n) * 1e-3
    return "t,tau_m,theta_m\n" + "".join(f"{a!r},{np.sin(50 * a)!r},{np.cos(50 * a)!r}\n"
                                           for a in t.tolist())


# ---- logs and FRF files (CSV) ------------------------------------------------------------

@FUZZ
@given(data=st.one_of(csv_texts().map(lambda s: s.encode("utf-8")), mutated_bytes()))
def test_validate_csv(tmp_path, capsys, data):
    f = _write(tmp_path, data)
    rc, err = run_cli(capsys, ["validate", f])
    rep = validate_file(f)
    assert (rc == 0) == rep.ok
    for line in err.splitlines():
        assert line.startswith(str(f)) or line.startswith("rsea-design validate:"), line
    # the readers agree with validate: they raise exactly when it finds a problem
    reader = read_frf if rep.kind == "frf" else read_log
    try:
        reader(f)
    except RseaError:
        assert not rep.ok
    else:
        assert rep.ok


@FUZZ
@given(data=st.one_of(csv_texts(st.integers(0, 40)).map(lambda s: s.encode("utf-8")),
                      mutated_bytes()))
def test_frf_and_identify_on_csv(tmp_path, capsys, data):
    f = _write(tmp_path, data)
    out = tmp_path / f"out{uuid.uuid4().hex[:6]}"
    rc, _ = run_cli(capsys, ["frf", f, "--out", out, "--input", "tau_m", "--output", "theta_m"])
    if rc == 0:
        assert [p.name for p in out.iterdir()] == [f"{f.stem}_frf.csv"]
    run_cli(capsys, ["identify", "inertia", f])


@FUZZ
@given(text=csv_texts(st.integers(1, 12)))
def test_fast_and_careful_parsers_agree(tmp_path, monkeypatch, text):
    """The numpy fast path gives what the line-by-line parser gives, for any text."""
    import rsea_design.io.logs as logs

    f = _write(tmp_path, text)
    fast = logs._scan_csv(f)
    monkeypatch.setattr(logs, "_scan_fast", lambda *a: None)
    slow = logs._scan_csv(f)
    monkeypatch.undo()
    assert fast.names == slow.names and fast.metadata == slow.metadata
    assert fast.problems == slow.problems and fast.header_line == slow.header_line
    assert np.array_equal(fast.row_lines, slow.row_lines)
    assert np.array_equal(fast.data, slow.data, equal_nan=True)
    assert np.array_equal(fast.bad_cells, slow.bad_cells)


# ---- MATLAB .mat --------------------------------------------------------------------------

MAT_VALUES = st.one_of(
    st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=0, max_size=6)
    .map(lambda v: np.array(v, dtype=float)),
    st.integers(-3, 3).map(np.int8),
    st.text(max_size=5),
    st.just(np.zeros((2, 3))),
    st.just(np.array(["a", "b"], dtype=object)),
    st.just(np.arange(150) * 1e-3),
)


@FUZZ
@given(variables=st.dictionaries(st.sampled_from(["t", "tau_m", "theta_m", "w", "re", "im",
                                                  "coherence", "x", "note"]),
                                 MAT_VALUES, min_size=0, max_size=4),
       corrupt=st.sampled_from([None, 10, 100, 200]))
def test_mat_files(tmp_path, capsys, variables, corrupt):
    import scipy.io

    f = tmp_path / f"m{uuid.uuid4().hex[:8]}.mat"
    scipy.io.savemat(str(f), variables)
    if corrupt is not None:
        raw = bytearray(f.read_bytes())
        if corrupt < len(raw):
            raw[corrupt] ^= 0xFF
            f.write_bytes(bytes(raw))
    run_cli(capsys, ["validate", f])
    try:
        read_log(f)
    except RseaError:
        pass


# ---- W JSON and TorqueController JSON -----------------------------------------------------

JSON_LEAVES = st.one_of(st.none(), st.booleans(), st.integers(-10, 10),
                        st.floats(allow_nan=False, allow_infinity=False), st.text(max_size=4))
JSON_VALUES = st.recursive(JSON_LEAVES, lambda kids: st.one_of(
    st.lists(kids, max_size=4), st.dictionaries(st.text(max_size=4), kids, max_size=4)),
    max_leaves=12)


def _mutate(doc, draw_key, draw_value):
    """Replace, drop or add one key of a JSON object (recursively into a sub-object)."""
    doc = json.loads(json.dumps(doc))
    target = doc
    key = draw_key(sorted(doc))
    if isinstance(target.get(key), dict) and target[key]:
        target = target[key]
        key = draw_key(sorted(target))
    action = draw_value(st.sampled_from(["replace", "drop", "add"]))
    if action == "drop":
        target.pop(key, None)
    elif action == "replace":
        target[key] = draw_value(JSON_VALUES)
    else:
        target[draw_value(st.text(min_size=1, max_size=6))] = draw_value(JSON_VALUES)
    return doc


@pytest.mark.parametrize("name", ["W.json", "controller.json", "controller_cli.json"])
@FUZZ
@given(data=st.data())
def test_json_loaders(tmp_path, capsys, name, data):
    base = json.loads((DATA / name).read_text(encoding="utf-8"))
    doc = _mutate(base, lambda keys: data.draw(st.sampled_from(keys)), data.draw)
    text = json.dumps(doc)
    if data.draw(st.booleans()):  # sometimes break the text itself
        cut = data.draw(st.integers(0, len(text)))
        text = text[:cut] + data.draw(st.sampled_from(["", "\xff", "]", "{", "NaN", "\x00"])) \
            + text[cut:]
    f = _write(tmp_path, text.encode("utf-8", "surrogateescape"), ".json")
    rc, err = run_cli(capsys, ["validate", f])
    if name == "W.json":
        from rsea_design.uncertainty import load_weight

        try:
            load_weight(f)
        except RseaError:
            pass


def test_shipped_json_examples_are_valid():
    for name in ("W.json", "controller.json", "controller_cli.json"):
        assert validate_file(DATA / name).ok, name


# ---- the injection corpus of issue 12 that concerns these loaders -------------------------

CORPUS = {
    "path-in-metadata.csv": "# amplitude_Nm: /../../../ESCAPED\n" + _valid_log_text(),
    "nul-bytes.csv": "t,tau_m\n0,\x001\n",
    "latin1.csv": "t,tau_m\n0,1\n".encode("utf-8") + b"\xe9\n",
    "bom-crlf.csv": "\ufeff" + _valid_log_text().replace("\n", "\r\n"),
    "bidi-name.csv": _valid_log_text().replace("tau_m", "tau\u202e_m", 1),
    "line-separator.csv": _valid_log_text().replace("\n", "\u2028", 3),
    "huge-values.csv": "t,tau_m\n" + "".join(f"{k * 1e-3},1e308\n" for k in range(150)),
    "tiny-w.csv": "w,re,im\n1e-300,1,0\n1,1,0\n1e300,1,0\n",
    "semicolons.csv": "t;tau_m\n0;1\n",
    "only-metadata.csv": "# a: b\n# c: d\n",
    "deep.json": "[" * 100000 + "]" * 100000,
    "deep-weight.json": '{"num": ' + "[" * 5000 + "]" * 5000 + ', "den": [1]}',
    "huge-int.json": '{"num": [' + "9" * 5000 + '], "den": [1]}',
    "nan.json": '{"num": [NaN], "den": [1, Infinity]}',
    "not-utf8.json": b'{"num": [1], "den": [1, \xff]}',
}


@pytest.mark.parametrize("name", sorted(CORPUS))
def test_injection_corpus(tmp_path, capsys, name):
    f = tmp_path / name
    data = CORPUS[name]
    f.write_bytes(data.encode("utf-8") if isinstance(data, str) else data)
    rc, err = run_cli(capsys, ["validate", f])
    if name not in ("path-in-metadata.csv", "bom-crlf.csv", "bidi-name.csv"):
        assert rc == 2, name
    if f.suffix == ".json":
        rc, _ = run_cli(capsys, ["synthesize", "--uncertainty", f])
        assert rc == 2
    else:
        out = tmp_path / "out"
        run_cli(capsys, ["frf", f, "--out", out])
        assert all(p.parent == out for p in tmp_path.rglob("*_frf.csv"))
        assert not any("ESCAPED" in str(p) for p in tmp_path.rglob("*"))
