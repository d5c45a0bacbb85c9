"""The exported C firmware as a shared library, stepped sample by sample through ctypes.

The files are those ``rsea-design export`` writes (``render_files``: rsea_gains.h,
rsea_controller.c/.h, rsea_torque_law.c/.h), compiled with the system C
compiler as C99 (``-fPIC -shared -O2 -ffp-contract=off``) with one more unit of our own,
``stranger_shim.c``, which only allocates nothing and exposes the size of the state, the init and
one step taking (motor angle, spring deflection, desired torque) with the other measurement
fields zero and ``contact = -1``.
"""

from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
from pathlib import Path

SHIM = r"""
#include <stddef.h>
#include "rsea_controller.h"

size_t stranger_state_size(void) { return sizeof(rsea_controller_state_t); }

void stranger_init(void *s) { rsea_controller_init((rsea_controller_state_t *)s); }

double stranger_step(void *s, double motor_angle_rad, double spring_deflection_rad,
                     double desired_torque_Nm)
{
    rsea_measurement_t m = {0};
    m.motor_angle_rad = (rsea_real_t)motor_angle_rad;
    m.spring_deflection_rad = (rsea_real_t)spring_deflection_rad;
    m.desired_torque_Nm = (rsea_real_t)desired_torque_Nm;
    m.contact = -1;
    return (double)rsea_controller_step((rsea_controller_state_t *)s, &m);
}
"""


def compiler() -> str | None:
    for c in ([os.environ["CC"]] if os.environ.get("CC") else []) + ["cc", "gcc", "clang"]:
        p = shutil.which(c)
        if p:
            return p
    return None


class Firmware:
    """One compiled firmware; :meth:`fresh` gives a step function with its own zeroed state."""

    def __init__(self, files: dict[str, str], workdir: Path, cc: str):
        workdir.mkdir(parents=True, exist_ok=True)
        for name, text in files.items():
            (workdir / name).write_text(text, encoding="utf-8")
        (workdir / "stranger_shim.c").write_text(SHIM, encoding="utf-8")
        sources = sorted(n for n in files if n.endswith(".c")) + ["stranger_shim.c"]
        lib = workdir / "libstranger_fw.so"
        cmd = [cc, "-std=c99", "-O2", "-fPIC", "-shared", "-ffp-contract=off", *sources,
               "-o", str(lib)]
        proc = subprocess.run(cmd, cwd=workdir, capture_output=True, text=True)
        if proc.returncode != 0:
            raise RuntimeError(f"firmware does not compile: {proc.stderr[:2000]}")
        self.lib = ctypes.CDLL(str(lib))
        self.lib.stranger_state_size.restype = ctypes.c_size_t
        self.lib.stranger_init.argtypes = [ctypes.c_void_p]
        self.lib.stranger_step.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double,
                                           ctypes.c_double]
        self.lib.stranger_step.restype = ctypes.c_double
        self.state_size = int(self.lib.stranger_state_size())

    def fresh(self):
        """A step ``(theta_m, deflection, tau_d) -> u`` on a freshly initialized state."""
        buf = ctypes.create_string_buffer(self.state_size)
        ptr = ctypes.cast(buf, ctypes.c_void_p)
        self.lib.stranger_init(ptr)
        fn = self.lib.stranger_step

        def step(theta_m: float, defl: float, tau_d: float) -> float:
            return fn(ptr, theta_m, defl, tau_d)
        step.buffer = buf                 # keep the state alive with the closure
        return step
