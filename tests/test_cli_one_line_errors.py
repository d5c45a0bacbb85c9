"""User errors on the command line: one line on stderr, exit 2, no traceback."""

from __future__ import annotations

import pytest

from rsea_design.cli import main
from rsea_design.errors import RseaError, yaml_problem

BAD_YAML = "name: x\nthis: is: not yaml\n"  # 'mapping values are not allowed' at line 2, column 9


@pytest.mark.parametrize("argv", [
    ["run", "{f}"],
    ["smc", "{f}"],
    ["export", "{f}"],   # not JSON either: the export's own one-line message
])
def test_bad_yaml_is_one_line(tmp_path, capsys, argv):
    f = tmp_path / "bad.yaml"
    f.write_text(BAD_YAML, encoding="utf-8")
    assert main([a.format(f=f) for a in argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert str(f) in err


def test_yaml_problem_names_line_and_column():
    import yaml

    with pytest.raises(yaml.YAMLError) as info:
        yaml.safe_load(BAD_YAML)
    assert yaml_problem(info.value) == "line 2, column 9: mapping values are not allowed here"


def test_multi_line_messages_are_joined(monkeypatch, capsys):
    import rsea_design.cli as cli

    def boom(args):
        raise RseaError("first part\n  second part\n")

    parser = cli.build_parser()
    monkeypatch.setattr(cli, "build_parser", lambda: parser)
    parser._subparsers._group_actions[0].choices["report"].set_defaults(func=boom)
    assert cli.main(["report", "x"]) == 2
    assert capsys.readouterr().err == "rsea-design report: error: first part second part\n"
