"""The generated C compiles as strict C99 and matches the Python discrete reference.

Tolerances from the issue: max |C - Python| <= 1e-5 of the command's range in double,
<= 1e-3 in float, over 10 s of a sine and 10 s of recorded walking (the shipped real
GaitPrint walk, and the bench's shipped walking log for the torque loop).
"""

from __future__ import annotations

import dataclasses
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

from rsea_design.export import (builtin_trajectories, load_design, render_files,
                                trajectory_from_log, verify_files)
from rsea_design.export.verify import FLOAT_FLAGS, STRICT_FLAGS
from rsea_design.io import read_log

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def designs(torque_results, smc_results):
    return {"torque_loop": load_design(torque_results), "smc": load_design(smc_results)}


@pytest.fixture(scope="module")
def trajectories(designs):
    out = {k: builtin_trajectories(d) for k, d in designs.items()}
    # the torque loop also runs the bench's shipped walking log (recorded on the cRSEA)
    assert [t.name for t in out["torque_loop"]] == ["sine", "walking", "bench-walk"]
    assert [t.name for t in out["smc"]] == ["sine", "walking"]
    return out


def test_log_trajectory_spring_deflection(designs):
    # tau_O = N_S k (theta_M/N_W - theta_S), theta_S = N_S theta_H ([TMECH12])
    log = read_log(ROOT / "data" / "logs" / "walking.csv")
    d = designs["torque_loop"]
    tr = trajectory_from_log(log, d)
    defl = log["theta_m"] / 10.0 - 6.0 * log["theta_h"]
    assert np.allclose(tr.spring_deflection_rad, defl, rtol=0, atol=1e-15)
    assert dataclasses.is_dataclass(tr)


@pytest.mark.parametrize("kind", ["torque_loop", "smc"])
@pytest.mark.parametrize("precision", ["double", "float"])
def test_strict_compile_header_alone_and_step(tmp_path, gcc, designs, kind, precision):
    files = render_files(designs[kind], precision)
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    # a translation unit that only includes the constants header (firmware without our step)
    (tmp_path / "only_header.c").write_text('#include "rsea_gains.h"\nint rsea_dummy;\n')
    flags = [*STRICT_FLAGS, *(FLOAT_FLAGS if precision == "float" else ())]
    for src in ("only_header.c", "rsea_controller.c"):
        proc = subprocess.run([gcc, *flags, "-c", src, "-o", src + ".o"], cwd=tmp_path,
                              capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr


def test_size_check_fails_the_build_when_sections_disagree(tmp_path, gcc, designs):
    text = render_files(designs["torque_loop"], "double")["rsea_gains.h"]
    bad = text.replace("#define RSEA_Q_NUM_SECTIONS 1", "#define RSEA_Q_NUM_SECTIONS 2")
    assert bad != text
    (tmp_path / "rsea_gains.h").write_text(bad)
    (tmp_path / "t.c").write_text('#include "rsea_gains.h"\n')
    proc = subprocess.run([gcc, *STRICT_FLAGS, "-c", "t.c"], cwd=tmp_path, capture_output=True,
                          text=True)
    assert proc.returncode != 0
    assert "rsea_check_q_sections" in proc.stderr


@pytest.mark.parametrize("kind", ["torque_loop", "smc"])
@pytest.mark.parametrize("precision,tol", [("double", 1e-5), ("float", 1e-3)])
def test_c_step_matches_python(designs, trajectories, gcc, kind, precision, tol):
    d = designs[kind]
    rep = verify_files(d, render_files(d, precision), precision, trajectories[kind], compiler=gcc)
    names = [t.name for t in rep.trajectories]
    assert "sine" in names and "walking" in names
    for t in rep.trajectories:
        assert t.n_samples == 10000                      # 10 s at 1 kHz
        assert t.range_Nm > 0.1                          # the command really moves
        assert t.relative_error <= tol, (t.name, t.relative_error)
        assert t.passed
    if precision == "double":
        # same operations in the same order (the torque loop: the template mirrors step.py;
        # the SMC: the generated C of the Function that Python evaluates): bit-identical
        assert max(t.max_abs_error_Nm for t in rep.trajectories) == 0.0


def test_header_values_read_back_exactly(designs):
    d = designs["torque_loop"]
    h = render_files(d, "double")["rsea_gains.h"]

    def value(name):
        m = re.search(rf"#define {name} (\S+)", h)
        assert m, name
        return float(m.group(1))

    assert value("RSEA_PID_KP") == d.pid_kp
    assert value("RSEA_PID_KI") == d.pid_ki_per_s
    assert value("RSEA_PID_KD") == d.pid_kd_s
    assert value("RSEA_SAMPLE_TIME_S") == 1e-3
    assert value("RSEA_N_S") == 6.0 and value("RSEA_N_W") == 10.0        # [TMECH12]
    assert value("RSEA_IE") == 4.255e-4                                  # [TMECH12] I_E
    rows = re.findall(r"\{ ([^{}]+) \}\s+/\* \[1\] section", h)
    sos = [tuple(float(v) for v in r.split(",")) for r in rows]
    assert np.allclose(sos, d.q_sos, rtol=0, atol=0)
    # every #define carries a unit comment
    for line in h.splitlines():
        if line.startswith("#define RSEA_") and not line.startswith("#define RSEA_GAINS_H"):
            assert re.search(r"/\* \[[^\]]+\]", line), line
    assert "CMSIS-DSP" in h and "-a1, -a2" in h


def test_smc_header_has_the_schedule(designs):
    h = render_files(designs["smc"], "float")["rsea_gains.h"]
    for name in ("RSEA_PHI_SWING", "RSEA_PHI_STANCE", "RSEA_PHI_TRANSITION_S", "RSEA_SMC_LAMBDA",
                 "RSEA_SMC_K", "RSEA_STANCE_GRF_FRACTION", "RSEA_FRICTION_A1", "RSEA_SPRING_K"):
        assert re.search(rf"#define {name} \S+f\s", h), name
    # [JMD11] Table 1 and the 5 % threshold, as float literals
    assert "#define RSEA_FRICTION_A1 1.509f" in h
    assert "#define RSEA_STANCE_GRF_FRACTION 0.05f" in h
