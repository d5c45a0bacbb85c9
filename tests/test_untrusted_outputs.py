"""Untrusted outputs (issue 23): no command destroys an input or writes through a link, a name
given on the command line is data (never YAML syntax), every argument error is one line, and
`findings` refuses a README without its markers with exit 2 and writes nothing.

Each test here failed on 00336f1 (the issue's probe); the one rule they exercise is
:func:`rsea_design.atomic.check_outputs` (with :func:`~rsea_design.atomic.output_folder`)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
import yaml

from tests.io.test_untrusted_inputs import one_line_error
from rsea_design.atomic import atomic_write, check_outputs, output_folder
from rsea_design.cli import main
from rsea_design.errors import OutputError
from rsea_design.report.findings import README_BEGIN, README_END
from rsea_design.study.runner import run_study

ROOT = Path(__file__).resolve().parents[1]
FRICTION = ROOT / "data" / "logs" / "friction.csv"
W_JSON = ROOT / "tests" / "io" / "data" / "W.json"
CONTROLLER = ROOT / "tests" / "io" / "data" / "controller.json"
DWELL = ROOT / "data" / "logs" / "closed_loop_frf_0.2Nm.csv"
MOTORBENCH = ROOT / "data" / "real" / "frf" / "motorbench_flexible_coupling" / \
    "MultisineTypeA_timeseries.csv"




def tree(folder: Path) -> dict[str, bytes | str]:
    """Every entry under ``folder``: file bytes, or the target of a link (not followed)."""
    out = {}
    for p in sorted(folder.rglob("*")):
        rel = str(p.relative_to(folder))
        out[rel] = ("-> " + str(p.readlink())) if p.is_symlink() else \
            (p.read_bytes() if p.is_file() else "dir")
    return out


@pytest.fixture(scope="module")
def study_out(tmp_path_factory) -> Path:
    """A study folder (friction identification and its one figure; about 5 s)."""
    d = tmp_path_factory.mktemp("outputs")
    study = d / "study.yaml"
    study.write_text(yaml.safe_dump({
        "name": "friction-only", "actuator": {"params": "bae2011_rsea"},
        "identify": {"friction": {"log": str(FRICTION), "method": "regression"}},
        "report": {"figures": True, "formats": ["png"]}}), encoding="utf-8")
    out = d / "out"
    run_study(study, out, quiet=True)
    return out


@pytest.fixture
def study_copy(study_out, tmp_path) -> Path:
    d = tmp_path / "study"
    shutil.copytree(study_out, d, symlinks=True)
    return d


# ---- data loss and writes outside the output ----------------------------------------------

def test_findings_out_equal_to_a_results_json_is_refused(study_copy, capsys):
    # 00336f1: exit 0, the study's results.json replaced by the findings JSON
    res = study_copy / "results.json"
    before = res.read_bytes()
    one_line_error(capsys, ["findings", study_copy, "--out", res], "--out", "is the input")
    assert res.read_bytes() == before
    assert main(["report", str(study_copy)]) == 0       # the study folder still works


def test_findings_out_equal_to_the_readme_is_refused(study_copy, tmp_path, capsys):
    readme = tmp_path / "README.md"
    readme.write_text(f"{README_BEGIN}\nold\n{README_END}\n", encoding="utf-8")
    one_line_error(capsys, ["findings", study_copy, "--out", readme, "--readme", readme],
                   "is the input")
    assert readme.read_text(encoding="utf-8") == f"{README_BEGIN}\nold\n{README_END}\n"


def test_examples_force_refuses_a_linked_subfolder(tmp_path, capsys):
    # 00336f1: `examples DIR --force` with DIR/studies -> elsewhere replaced elsewhere's files
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "kong2012_crsea.yaml").write_text("mine\n", encoding="utf-8")
    d = tmp_path / "ex"
    d.mkdir()
    (d / "keep.txt").write_text("keep\n", encoding="utf-8")
    (d / "studies").symlink_to(elsewhere)
    before, outside = tree(d), tree(elsewhere)
    one_line_error(capsys, ["examples", d, "--force"], f"{d / 'studies'}", "symbolic link")
    assert tree(elsewhere) == outside and tree(d) == before   # nothing written anywhere


def test_report_refuses_a_linked_figures_folder(study_copy, tmp_path, capsys):
    # 00336f1: `report DIR` with DIR/figures -> elsewhere wrote the figures there (and deleted
    # the .png files there that it does not draw)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "holiday.png").write_bytes(b"\x89PNG mine")
    shutil.rmtree(study_copy / "figures")
    (study_copy / "figures").symlink_to(elsewhere)
    before = tree(study_copy)
    one_line_error(capsys, ["report", study_copy], "figures", "symbolic link")
    assert tree(elsewhere) == {"holiday.png": b"\x89PNG mine"}
    assert tree(study_copy) == before


def test_run_refuses_a_linked_figures_folder_before_any_stage(tmp_path, capsys):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    out = tmp_path / "out"
    out.mkdir()
    (out / "figures").symlink_to(elsewhere)
    study = tmp_path / "study.yaml"
    study.write_text(yaml.safe_dump({
        "name": "s", "actuator": {"params": "bae2011_rsea"},
        "identify": {"friction": {"log": str(FRICTION), "method": "regression"}}}),
        encoding="utf-8")
    one_line_error(capsys, ["run", study, "--out", out, "--quiet"], "figures", "symbolic link")
    assert tree(out) == {"figures": f"-> {elsewhere}"} and tree(elsewhere) == {}


def _link(tmp_path: Path, name: str) -> tuple[Path, Path]:
    """``tmp_path/name`` as a link to a file elsewhere; returns (link, target)."""
    target = tmp_path / "elsewhere" / name
    target.parent.mkdir(exist_ok=True)
    target.write_text("the user's file\n", encoding="utf-8")
    link = tmp_path / "outdir" / name
    link.parent.mkdir(exist_ok=True)
    link.unlink(missing_ok=True)
    link.symlink_to(target)
    return link, target


#: (command line with {link} and {dir}, the linked output's name)
LINKED_OUTPUTS = [
    (["findings", "{study}", "--out", "{link}"], "f.json"),
    (["findings", "{study}", "--readme", "{link}"], "README.md"),
    (["uncertainty", str(DWELL), "--out", "{link}"], "w.json"),
    (["synthesize", "--uncertainty", str(W_JSON), "--out", "{link}"], "ctl.json"),
    (["import", "motorbench", str(MOTORBENCH), "--out", "{link}"], "mb.csv"),
    (["export", str(CONTROLLER), "--header", "{link}"], "x.h"),
    (["export", str(CONTROLLER), "--header", "{dir}/x.h", "--source", "{link}"], "s.c"),
    (["frf", str(DWELL), "--out", "{dir}"], "closed_loop_frf_0.2Nm_frf.csv"),
    (["bench", "friction", "--out", "{dir}"], "friction.csv"),
    (["init", "rsea", "{dir}"], "params.yaml"),
    (["init", "crsea", "{dir}"], "logs"),
    (["run", "{studyfile}", "--out", "{dir}"], "results.json"),
    (["run", "{studyfile}", "--out", "{dir}"], ".cache"),
    (["report", "{dir}"], "report.html"),
    (["examples", "{dir}", "--force"], "studies"),
]


@pytest.mark.parametrize("argv,name", LINKED_OUTPUTS, ids=[f"{a[0]}-{n}" for a, n in
                                                            LINKED_OUTPUTS])
def test_no_command_writes_through_or_replaces_a_link(study_out, tmp_path, capsys, argv, name):
    # 00336f1: exit 0, the link replaced by a file (or, for a linked folder, written through)
    d = tmp_path / "outdir"
    if argv[0] == "report":
        shutil.copytree(study_out, d, symlinks=True)
    link, target = _link(tmp_path, name)
    studyfile = tmp_path / "study.yaml"
    studyfile.write_text(yaml.safe_dump({
        "name": "s", "actuator": {"params": "bae2011_rsea"},
        "identify": {"friction": {"log": str(FRICTION), "method": "regression"}}}),
        encoding="utf-8")
    fmt = {"link": link, "dir": d, "study": study_out, "studyfile": studyfile}
    one_line_error(capsys, [a.format(**fmt) for a in argv], "symbolic link")
    assert link.is_symlink() and target.read_text(encoding="utf-8") == "the user's file\n"


def test_check_outputs_rule(tmp_path):
    root = tmp_path / "out"
    (root / "sub").mkdir(parents=True)
    (tmp_path / "else").mkdir()
    (root / "ln").symlink_to(tmp_path / "else")
    (root / "file").write_text("x", encoding="utf-8")
    check_outputs([root / "sub" / "a.csv", root / "new" / "b.csv"], root=root)
    for bad, what in [(root / "ln" / "a.csv", "symbolic link inside the output folder"),
                      (root / "ln", "is a symbolic link"),
                      (root / ".." / "else" / "a.csv", "outside the output folder"),
                      (tmp_path / "else" / "a.csv", "outside the output folder"),
                      (root / "file" / "a.csv", "is a file; expected a folder")]:
        with pytest.raises(OutputError, match=what):
            check_outputs([bad], root=root)
    with pytest.raises(OutputError, match="symbolic link"):
        output_folder(root, "ln", "deeper")
    with pytest.raises(OutputError, match="symbolic link"):
        atomic_write(root / "ln" / "x.csv", "x", root=root)
    assert not (tmp_path / "else" / "x.csv").exists() and not (tmp_path / "else" / "deeper").exists()
    # the output folder itself may be a link (the folder the user named)
    (tmp_path / "alias").symlink_to(root)
    assert atomic_write(tmp_path / "alias" / "sub" / "c.csv", "c", root=tmp_path / "alias") \
        .read_text(encoding="utf-8") == "c"


# ---- a name given on the command line is data ------------------------------------------------

INJECTION = "x\nvalues: {}\nmodel: crsea\n..."


@pytest.mark.parametrize("actuator", ["rsea", "crsea"])
def test_init_name_with_a_line_break_is_refused(tmp_path, capsys, actuator):
    # 00336f1: exit 0, the lines became top-level keys of study.yaml and broke params.yaml
    d = tmp_path / "new"
    one_line_error(capsys, ["init", actuator, d, "--name", INJECTION], "--name")
    assert not d.exists()


@pytest.mark.parametrize("name", ["x: {}", "# not a comment", "a #b", "{a: 1}", "[1, 2]",
                                  "'\"", "&anchor *alias", "!!python/object:os.system", "- x",
                                  "null", "true", "1e3", "--- x", "x\\ny", "é ü \u2603"])
def test_init_writes_any_printable_name_as_data(tmp_path, capsys, name):
    # 00336f1: the name was pasted into the YAML text (`name: x: {}` does not parse)
    for actuator in ("rsea", "crsea"):
        d = tmp_path / actuator
        assert main(["init", actuator, str(d), "--name", name]) == 0, capsys.readouterr().err
        capsys.readouterr()
        study = yaml.safe_load((d / "study.yaml").read_text(encoding="utf-8"))
        params = yaml.safe_load((d / "params.yaml").read_text(encoding="utf-8"))
        assert study["name"] == params["name"] == name
        assert study["report"]["title"].startswith(f"{name}: ")
        assert set(params) == {"name", "model", "citation", "values"}
        assert params["model"] == actuator and study["actuator"]["type"] == actuator
        # no line of either file holds the name outside a value (comments are our own text)
        for text in ((d / "study.yaml").read_text(encoding="utf-8"),
                     (d / "params.yaml").read_text(encoding="utf-8")):
            assert all(name not in ln for ln in text.splitlines() if ln.lstrip().startswith("#"))


def test_init_name_length_is_bounded(tmp_path, capsys):
    one_line_error(capsys, ["init", "rsea", tmp_path / "n", "--name", "n" * 10_000], "--name")


# ---- argument errors: one line, exit 2 ------------------------------------------------------

@pytest.mark.parametrize("argv,needle", [
    (["run"], "the following arguments are required"),
    (["nosuchcommand"], "invalid choice"),
    (["bench", "nosuch", "--out", "x"], "invalid choice"),
    (["bench", "friction", "--out", "x", "--seed", "abc"], "invalid int value"),
    (["validate", "f.csv", "--no-such-flag"], "unrecognized arguments"),
    (["run", "s.yaml", "--progress", "--quiet"], "not allowed with argument"),
])
def test_argument_errors_are_one_line(capsys, argv, needle):
    # 00336f1: argparse's usage line(s) and then the error: 2 to 4 lines
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err and err.startswith("rsea-design"), err
    assert "usage:" not in err


def test_help_is_unchanged(capsys):
    with pytest.raises(SystemExit) as info:
        main(["run", "--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: rsea-design run") and "--out DIR" in out


# ---- findings without markers: exit 2, one line, nothing written ---------------------------

@pytest.mark.parametrize("text", ["# no block\n", "", f"{README_END}\n{README_BEGIN}\n",
                                  f"{README_BEGIN}\nonly the start\n",
                                  "<!-- findings:begin -->\n<!-- findings:end -->\n"])
def test_findings_readme_without_markers_writes_nothing(study_out, tmp_path, capsys, text):
    # 00336f1: --out was written before the README was found to have no block
    readme = tmp_path / "README.md"
    readme.write_text(text, encoding="utf-8")
    out = tmp_path / "findings.json"
    one_line_error(capsys, ["findings", study_out, "--out", out, "--readme", readme],
                   str(readme), "findings:begin")
    assert not out.exists() and readme.read_text(encoding="utf-8") == text


def test_findings_json_lists_the_study(study_out, tmp_path, capsys):
    out = tmp_path / "findings.json"
    assert main(["findings", str(study_out), "--out", str(out)]) == 0
    assert [s["study"] for s in json.loads(out.read_text(encoding="utf-8"))["studies"]] == \
        ["friction-only"]
