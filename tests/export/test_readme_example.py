"""The firmware example of the export guide compiles against the exported files and runs."""

from __future__ import annotations

import subprocess
from pathlib import Path

from rsea_design.export import lawgen, load_design, render_files
from rsea_design.export.verify import FLOAT_FLAGS, STRICT_FLAGS

#: the firmware example of the export guide (docs/guide/export.md), read from the page itself
_GUIDE = (Path(__file__).resolve().parents[2] / "docs" / "guide" / "export.md").read_text(encoding="utf-8")
EXAMPLE = _GUIDE.split("```c\n", 1)[1].split("```", 1)[0]


STUBS = """\
#include "rsea_gains.h"
static rsea_real_t read_motor_angle_rad(void) { return (rsea_real_t)0.01; }
static rsea_real_t read_spring_deflection_rad(void) { return (rsea_real_t)0.001; }
static rsea_real_t read_knee_angle_rad(void) { return (rsea_real_t)0.0; }
static rsea_real_t desired_torque_Nm(void) { return (rsea_real_t)0.5; }
static int foot_contact(void) { return 1; }
static rsea_real_t last;
static void set_motor_torque_Nm(rsea_real_t u) { last = u; }
"""

MAIN = """\
#include <stdio.h>
int main(void)
{
    int k;
    control_init();
    for (k = 0; k < 1000; ++k) {
        control_isr();
    }
    printf("%.9g\\n", (double)last);
    return 0;
}
"""


def test_readme_example_compiles_and_runs(tmp_path, gcc, torque_results):
    for name, text in render_files(load_design(torque_results), "float").items():
        (tmp_path / name).write_text(text)
    (tmp_path / "app.c").write_text(STUBS + EXAMPLE + MAIN)
    flags = [*STRICT_FLAGS, *FLOAT_FLAGS]
    # the law's generated unit with its documented extra flag (the guide says so)
    objs = []
    for src in ("rsea_torque_law.c",):
        proc = subprocess.run([gcc, *flags, *lawgen.GENERATED_FLAGS, "-c", src], cwd=tmp_path,
                              capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr
        objs.append(src[:-2] + ".o")
    proc = subprocess.run([gcc, *flags, "app.c", "rsea_controller.c", *objs, "-o", "app"],
                          cwd=tmp_path, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    out = subprocess.run([str(tmp_path / "app")], capture_output=True, text=True, check=True)
    u = float(out.stdout)
    assert abs(u) <= 2.29 + 1e-6            # within the cRSEA torque limit (stall torque)
