"""The generated units build with ``-std=c99 -Wall -Wextra -Werror -pedantic`` and no extra
flag, for the host (cc) and for the target (arm-none-eabi-gcc, when installed)."""

from __future__ import annotations

import shutil
import subprocess

import pytest

from rsea_design.export import load_design, render_files
from rsea_design.export import target as tgt
from rsea_design.export.verify import FLOAT_FLAGS, STRICT_FLAGS


@pytest.mark.parametrize("compiler", ["host", "arm-none-eabi-gcc"])
@pytest.mark.parametrize("precision", ["float", "double"])
def test_generated_units_build_with_the_strict_flags_alone(tmp_path, gcc, torque_results,
                                                           smc_results, compiler, precision):
    if compiler == "host":
        cc, extra = gcc, ()
    else:
        if shutil.which(compiler) is None:
            pytest.skip(f"{compiler} not installed (Debian: {', '.join(tgt.PACKAGES[:2])})")
        cc, extra = compiler, tgt.CORES["cortex-m3"]["flags"]
    flags = [*STRICT_FLAGS, *(FLOAT_FLAGS if precision == "float" else ()), *extra, "-O2"]
    for kind, results in (("torque_loop", torque_results), ("smc", smc_results)):
        files = render_files(load_design(results), precision)
        folder = tmp_path / kind
        folder.mkdir()
        for name, text in files.items():
            (folder / name).write_text(text)
        for src in (n for n in files if n.endswith(".c")):
            proc = subprocess.run([cc, *flags, "-c", src, "-o", src + ".o"], cwd=folder,
                                  capture_output=True, text=True)
            assert proc.returncode == 0, f"{kind} {src}: {proc.stderr}"
