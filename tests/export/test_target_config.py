"""The target of ``export --verify --target``: its defaults, the study's section, refusals,
and the one-line failure without the cross tools (no emulator needed)."""

from __future__ import annotations

import pytest

from rsea_design.errors import ExportError
from rsea_design.export import target as tgt
from rsea_design.study.schema import StudyConfig, TargetSection


def test_defaults_are_the_tmech12_board():
    # [TMECH12]'s board: Stellaris LM3S8962, Cortex-M3 at 50 MHz, no FPU, 256 KB flash, 64 KB RAM
    t = tgt.Target()
    assert (t.core, t.clock_hz, t.fpu, t.flash_bytes, t.ram_bytes) == \
        ("cortex-m3", 50e6, False, 262144, 65536)
    assert t.cpi == (1.0, 1.5) and t.max_share == 0.5


def test_schema_section_has_the_same_defaults_and_refuses_an_fpu():
    sec = TargetSection()
    assert tgt.Target(**sec.model_dump()) == tgt.Target()
    with pytest.raises(ValueError, match="fpu"):
        TargetSection(fpu=True)
    with pytest.raises(ValueError, match="cpi"):
        TargetSection(cpi=(2.0, 1.0))
    assert StudyConfig(target={"clock_hz": 80e6}).target.clock_hz == 80e6


def test_target_from_config():
    assert tgt.target_from_config(None, "cortex-m3") == tgt.Target()
    t = tgt.target_from_config({"target": {"core": "cortex-m3", "clock_hz": 80e6,
                                           "cpi": [1.0, 2.0], "max_share": 0.25,
                                           "flash_bytes": 131072}}, "cortex-m3")
    assert (t.clock_hz, t.cpi, t.max_share, t.flash_bytes) == (80e6, (1.0, 2.0), 0.25, 131072)
    for bad, field in (({"clock_hz": "fast"}, "clock_hz"), ({"cpi": [1.0]}, "cpi"),
                       ({"fpu": True}, "fpu"), ({"flash_bytes": 1.5}, "flash_bytes"),
                       ({"clock": 1.0}, "clock"), ({"max_share": 2.0}, "max_share")):
        with pytest.raises(ExportError, match=field):
            tgt.target_from_config({"target": bad}, "cortex-m3")
    with pytest.raises(ExportError, match="--target"):
        tgt.target_from_config(None, "cortex-m7")


def test_without_the_tools_one_line_names_the_debian_packages(monkeypatch):
    monkeypatch.setattr(tgt.shutil, "which", lambda name: None)
    with pytest.raises(ExportError) as err:
        tgt.require_tools()
    msg = str(err.value)
    assert "\n" not in msg
    for pkg in ("gcc-arm-none-eabi", "libnewlib-arm-none-eabi", "qemu-system-arm"):
        assert pkg in msg


def test_verdict_rule():
    t = tgt.Target()        # max_share 0.5 at CPI 1.0-1.5
    assert tgt._verdict(t, (0.30, 0.45), 1000, 100, 300, ())[0] == "ok"
    v, msgs = tgt._verdict(t, (0.40, 0.60), 1000, 100, 300, ())
    assert v == "warn" and "CPI 1.5" in msgs[0]
    assert tgt._verdict(t, (0.55, 0.80), 1000, 100, 300, ())[0] == "refuse"
    assert tgt._verdict(t, (0.1, 0.2), 300000, 100, 300, ())[0] == "refuse"     # flash


def test_cli_target_needs_verify(tmp_path, torque_results, capsys):
    import json

    from rsea_design.cli import main

    path = tmp_path / "r.json"
    path.write_text(json.dumps(torque_results))
    assert main(["export", str(path), "--header", str(tmp_path / "g.h"),
                 "--target", "cortex-m3"]) == 2
    assert "--target: needs --verify" in capsys.readouterr().err
    assert not (tmp_path / "g.h").exists()
