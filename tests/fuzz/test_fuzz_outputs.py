"""Fuzz families of issue 23: links as outputs, and hostile names into YAML.

- Links as outputs: for every command that writes, one of the files or subfolders it writes
  is made a symbolic link (to a file elsewhere, a folder elsewhere, nowhere, an input, or
  relative through ``..``). Every case exits 2 with one line naming the link, the link is
  left as it was, and nothing outside the output folder changes.
- Names into YAML: any name given to ``init --name`` is refused in one line or written as a
  YAML value (the files parse, the name round-trips, and everything else is what a plain
  name gives); the other name-taking flags give exit 0 or 2 with one line, never a traceback.

Hypothesis runs few examples with no deadline (``RSEA_FUZZ_EXAMPLES=500`` searches longer).
"""

from __future__ import annotations

import json
import os
import shutil
import uuid
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rsea_design.cli import main
from rsea_design.export.examples import paper_results
from rsea_design.study.runner import run_study

ROOT = Path(__file__).resolve().parents[2]
FRICTION = ROOT / "data" / "logs" / "friction.csv"
DWELL = ROOT / "data" / "logs" / "closed_loop_frf_0.2Nm.csv"
W_JSON = ROOT / "tests" / "io" / "data" / "W.json"
MOTORBENCH = ROOT / "data" / "real" / "frf" / "motorbench_flexible_coupling" / \
    "MultisineTypeA_timeseries.csv"

_N = int(os.environ.get("RSEA_FUZZ_EXAMPLES", "0"))
FUZZ = settings(max_examples=_N or 25, deadline=None, derandomize=not _N,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow])


def run_cli(capsys, argv) -> tuple[int, str]:
    """Run in-process: exit 0 or 2, one line on stderr for 2, never a traceback."""
    try:
        rc = main([str(a) for a in argv])
    except SystemExit as stop:          # argparse's refusals (one line, exit 2)
        rc = stop.code
    err = capsys.readouterr().err
    assert rc in (0, 2), (rc, err)
    assert "Traceback" not in err
    if rc == 2:
        assert err.count("\n") == 1, err
    return rc, err


def snapshot(folder: Path) -> dict:
    """Every entry under ``folder``: bytes, 'dir', or a link's target (not followed)."""
    out = {}
    for p in sorted(folder.rglob("*")):
        out[str(p.relative_to(folder))] = ("-> " + os.readlink(p)) if p.is_symlink() else \
            (p.read_bytes() if p.is_file() else "dir")
    return out


@pytest.fixture(scope="module")
def study(tmp_path_factory) -> tuple[Path, Path]:
    """(a study file, a folder it was run into, an exportable results file): friction
    identification and its one figure; the paper's torque loop."""
    d = tmp_path_factory.mktemp("fuzz_outputs")
    f = d / "study.yaml"
    f.write_text(yaml.safe_dump({
        "name": "friction-only", "actuator": {"params": "bae2011_rsea"},
        "identify": {"friction": {"log": str(FRICTION), "method": "regression"}},
        "report": {"figures": True, "formats": ["png"]}}), encoding="utf-8")
    run_study(f, d / "out", quiet=True)
    # an exportable design (the [TMECH12] torque loop at K_P = 2, stable at 1 kHz)
    (d / "paper.json").write_text(json.dumps(paper_results(kp=2.0)), encoding="utf-8")
    return f, d / "out", d / "paper.json"


#: every command that writes: its command line ({out}: the output folder) and the paths,
#: relative to {out}, of the files and subfolders it writes
WRITERS = {
    "findings-out": (["findings", "{done}", "--out", "{out}/f.json"], ["f.json"]),
    "findings-readme": (["findings", "{done}", "--readme", "{out}/README.md"], ["README.md"]),
    "uncertainty": (["uncertainty", DWELL, "--out", "{out}/w.json"], ["w.json"]),
    "synthesize": (["synthesize", "--uncertainty", W_JSON, "--out", "{out}/c.json"], ["c.json"]),
    "import": (["import", "motorbench", MOTORBENCH, "--out", "{out}/mb.csv"], ["mb.csv"]),
    "export": (["export", "{results}", "--header", "{out}/x.h", "--source", "{out}/s.c"],
               ["x.h", "s.c", "s.h"]),
    "frf": (["frf", DWELL, "--out", "{out}"], ["closed_loop_frf_0.2Nm_frf.csv"]),
    "bench": (["bench", "friction", "--out", "{out}"], ["friction.csv"]),
    "init": (["init", "crsea", "{out}"], ["params.yaml", "study.yaml", "logs"]),
    "run": (["run", "{study}", "--out", "{out}", "--quiet"],
            ["results.json", "report.html", "figures", ".cache"]),
    "report": (["report", "{out}"], ["report.html", "figures", "figures/x.png"]),
    "examples": (["examples", "{out}", "--force"],
                 ["studies", "data", "data/logs", "data/real/gait", "studies/kong2012_crsea.yaml",
                  "data/logs/friction.csv", "data/real/README.md"]),
}
LINK_KINDS = ("file", "folder", "dangling", "input", "relative")


@st.composite
def linked_outputs(draw):
    cmd = draw(st.sampled_from(sorted(WRITERS)))
    return cmd, draw(st.sampled_from(WRITERS[cmd][1])), draw(st.sampled_from(LINK_KINDS))


@FUZZ
@given(case=linked_outputs())
def test_links_as_outputs(tmp_path_factory, capsys, study, case):
    cmd, rel, kind = case
    argv, _ = WRITERS[cmd]
    base = tmp_path_factory.mktemp(f"link{uuid.uuid4().hex[:6]}")
    out, elsewhere = base / "out", base / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "mine.txt").write_text("the user's file\n", encoding="utf-8")
    (elsewhere / "folder").mkdir()
    (elsewhere / "folder" / "kept.png").write_bytes(b"\x89PNG the user's")
    if cmd == "report":
        shutil.copytree(study[1], out, symlinks=True)
    else:
        out.mkdir()
        (out / "keep.txt").write_text("kept\n", encoding="utf-8")  # examples --force: non-empty
    link = out / rel
    link.parent.mkdir(parents=True, exist_ok=True)
    if link.is_dir() and not link.is_symlink():
        shutil.rmtree(link)
    link.unlink(missing_ok=True)
    target = {"file": elsewhere / "mine.txt", "folder": elsewhere / "folder",
              "dangling": elsewhere / "missing", "input": FRICTION,
              "relative": Path(os.path.relpath(elsewhere / "mine.txt", link.parent))}[kind]
    link.symlink_to(target)
    before_out, before_else = snapshot(out), snapshot(elsewhere)
    fmt = {"out": out, "done": study[1], "study": study[0], "results": study[2]}
    rc, err = run_cli(capsys, [str(a).format(**fmt) for a in argv])
    assert rc == 2 and "symbolic link" in err, (cmd, rel, kind, err)
    assert snapshot(elsewhere) == before_else
    assert snapshot(out) == before_out
    assert FRICTION.read_bytes()[:40].startswith(b"#")       # the shipped input untouched


# ---- names into YAML -------------------------------------------------------------------

HOSTILE = ["\n", "\r\n", "\r", "#", " #", ": ", ":", "{}", "{", "]", "[", "'", '"', "\x00",
           "\u2028", "\u2029", "\x85", "\t", "&a ", "*a", "!!python/object:os.system ", "|",
           ">", "- ", "? ", "%YAML 1.1", "---", "...", "\u00e9", "\ufeff", "\\", "`", "@", ",",
           " ", "\x1b[31m", "\u202e", "${HOME}", "{{name}}", "{name}", "%s"]
NAMES = st.one_of(
    st.lists(st.one_of(st.sampled_from(HOSTILE), st.text(max_size=4)), max_size=8).map("".join),
    st.integers(150, 20_000).map(lambda n: "n" * n))


def _init(tmp_path_factory, actuator: str, name: str | None, capsys):
    d = tmp_path_factory.mktemp(f"init{uuid.uuid4().hex[:6]}") / "new"
    argv = ["init", actuator, d] + ([] if name is None else ["--name", name])
    rc, err = run_cli(capsys, argv)
    return d, rc, err


def _parsed(d: Path) -> tuple[dict, dict]:
    return (yaml.safe_load((d / "study.yaml").read_text(encoding="utf-8")),
            yaml.safe_load((d / "params.yaml").read_text(encoding="utf-8")))


def _comments(path: Path) -> list[str]:
    return [ln for ln in path.read_text(encoding="utf-8").splitlines() if ln.startswith("#")]


@FUZZ
@given(name=NAMES, actuator=st.sampled_from(["rsea", "crsea"]))
def test_names_into_yaml_through_init(tmp_path_factory, capsys, name, actuator):
    d, rc, err = _init(tmp_path_factory, actuator, name, capsys)
    if rc == 2:
        assert "--name" in err and not d.exists()
        return
    study, params = _parsed(d)
    assert study["name"] == params["name"] == name
    # everything else is what a plain name gives: no key injected, no comment changed
    ref = _init(tmp_path_factory, actuator, "plain", capsys)[0]
    ref_study, ref_params = _parsed(ref)
    for doc, ref_doc in ((study, ref_study), (params, ref_params)):
        assert set(doc) == set(ref_doc)
    assert study["description"] == ref_study["description"].replace("plain", name, 1)
    assert study["report"]["title"] == ref_study["report"]["title"].replace("plain", name, 1)
    assert {k: v for k, v in study.items() if k not in ("name", "description", "report")} == \
        {k: v for k, v in ref_study.items() if k not in ("name", "description", "report")}
    assert params["values"] == ref_params["values"] and params["model"] == actuator
    for f in ("study.yaml", "params.yaml"):     # comments are the toolkit's own text
        assert _comments(d / f) == _comments(ref / f)


@FUZZ
@given(name=NAMES)
def test_names_into_yaml_from_the_folder_name(tmp_path_factory, capsys, name):
    # the default name is DIR's: a folder name is data too
    base = tmp_path_factory.mktemp(f"dir{uuid.uuid4().hex[:6]}")
    leaf = name.replace("/", "_").replace("\x00", "_")[:200].strip(". ") or "x"
    try:
        (base / leaf).mkdir()
    except OSError:
        return                                  # not a folder name this file system takes
    rc, err = run_cli(capsys, ["init", "rsea", base / leaf])
    if rc == 0:
        study = yaml.safe_load((base / leaf / "study.yaml").read_text(encoding="utf-8"))
        assert study["name"] == leaf
    else:
        assert "--name (default: DIR's name)" in err


#: the other flags that take a name (a parameter set, a rig, a column, a side)
NAME_FLAGS = [
    ["bench", "friction", "--out", "{out}", "--params", "{name}"],
    ["bench", "friction", "--out", "{out}", "--rig", "{name}"],
    ["export", W_JSON, "--header", "{out}/x.h", "--params", "{name}"],
    ["synthesize", "--uncertainty", W_JSON, "--params", "{name}"],
    ["frf", DWELL, "--out", "{out}", "--input", "{name}"],
    ["frf", DWELL, "--out", "{out}", "--output", "{name}"],
    ["import", "gaitprint", ROOT / "data" / "real" / "gait" / "gaitprint" / "healthy_young.csv",
     "--out", "{out}/g.csv", "--side", "{name}"],
]


@FUZZ
@given(name=NAMES.filter(lambda s: len(s) < 5000), argv=st.sampled_from(NAME_FLAGS))
def test_names_through_other_flags(tmp_path_factory, capsys, name, argv):
    out = tmp_path_factory.mktemp(f"flag{uuid.uuid4().hex[:6]}")
    rc, err = run_cli(capsys, [str(a).replace("{out}", str(out)).replace("{name}", name)
                               if isinstance(a, str) else a for a in argv])
    if rc == 0:             # a name that happens to be valid: whatever it wrote stays inside
        assert all(out in p.parents for p in out.rglob("*"))
