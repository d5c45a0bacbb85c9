"""``export --verify --target cortex-m3``: the exported C on an emulated board.

Processor-in-the-loop without the board: :func:`verify_on_target` cross-compiles the files
the export writes for the target (``arm-none-eabi-gcc -mcpu=cortex-m3 -mthumb
-mfloat-abi=soft``, the strict flags of :mod:`.verify`, ``-O2 -ffp-contract=off``, newlib
with semihosting: ``--specs=rdimon.specs``), runs them in ``qemu-system-arm -M lm3s6965evb``
(a Stellaris board of the [TMECH12] LM3S8962's family) on the trajectories of the host
``--verify`` (the same inputs, as doubles, cast to ``rsea_real_t`` as the host harness does),
and compares every command with the host build of the same C (bit for bit) and with the Python
reference (:func:`~.verify.compare`: the host tolerance).

The instructions of each step are counted in the emulator: a QEMU TCG plugin
(``templates/rsea_insn_count_plugin.c``, built with the host's C compiler; Debian's QEMU
loads plugins but ships none) adds one per executed guest instruction and records the count
at each call of the harness's marker, called right before and right after each step; the
cost of an empty marker pair, measured first, is subtracted. So a step's count is the call
of ``rsea_controller_step``, its body and its return. The time of the worst step is an
estimate from it: ``instructions x CPI / clock`` for the target's CPI range (the M3 runs most
instructions in one cycle; loads, branches, multiplies and flash wait states make more), as a
share of the design's sample period. Stack: the harness paints the words below the stack
pointer before each step and finds the deepest one the step changed. Flash and RAM: the
controller's objects linked alone with ``--gc-sections`` and libgcc (what a firmware pays for
them; ``arm-none-eabi-size``).

The verdict (:attr:`TargetReport.verdict`): ``refuse`` when even at the lowest CPI the worst
step takes more than the target's ``max_share`` of the period, or flash/RAM do not fit, or an
output differs from the host build or from Python beyond the tolerance; ``warn`` when only the
highest CPI exceeds it; else ``ok``. Without the tools the check fails with one line naming
the Debian packages (:data:`PACKAGES`).
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from ..controller.design import ControllerDesign
from ..controller.step import Trajectory
from ..errors import ExportError
from ..results import Result
from . import lawgen
from .ctext import c_name
from .render import TEMPLATE_DIR, _env
from .verify import (FLOAT_FLAGS, STRICT_FLAGS, TrajectoryCheck, builtin_trajectories, compare,
                     compile_step, run_c)

#: the Debian packages the check needs
PACKAGES = ("gcc-arm-none-eabi", "libnewlib-arm-none-eabi", "qemu-system-arm")
#: the cores the check knows: compiler flags and the emulated board
CORES = {"cortex-m3": {"flags": ("-mcpu=cortex-m3", "-mthumb", "-mfloat-abi=soft"),
                       "machine": "lm3s6965evb", "flash_bytes": 256 * 1024,
                       "ram_bytes": 64 * 1024}}
#: optimization and exactness flags of the target build (as the host --verify)
OPT_FLAGS = ("-O2", "-ffp-contract=off", "-ffunction-sections", "-fdata-sections")
#: seconds the emulator may run on one trajectory
QEMU_TIMEOUT_S = 600
PLUGIN_SOURCE = TEMPLATE_DIR / "rsea_insn_count_plugin.c"
LINKER_SCRIPT = TEMPLATE_DIR / "rsea_target.ld"


@dataclasses.dataclass(frozen=True)
class Target(Result):
    """A firmware target: the core, its clock, FPU, memories, CPI range and time budget.

    The defaults are the [TMECH12] board's (Stellaris LM3S8962: Cortex-M3 at 50 MHz, no FPU,
    256 KB flash, 64 KB RAM), CPI 1.0 to 1.5 and at most half of the sample period.
    """

    kind = "export_target"
    core: str = "cortex-m3"
    clock_hz: float = 50e6
    fpu: bool = False
    flash_bytes: int = 256 * 1024
    ram_bytes: int = 64 * 1024
    cpi: tuple[float, float] = (1.0, 1.5)
    max_share: float = 0.5

    def __post_init__(self):
        if self.core not in CORES:
            raise ExportError(f"target core: found {self.core!r}, expected one of "
                              f"{', '.join(CORES)}")
        if self.fpu:
            raise ExportError(f"target fpu: found true, expected false (a {self.core} has no "
                              "FPU: the build is soft-float, -mfloat-abi=soft)")
        lo, hi = self.cpi
        if not (0 < lo <= hi <= 20) or not (0 < self.max_share <= 1) \
                or not 0 < self.clock_hz < math.inf or min(self.flash_bytes, self.ram_bytes) <= 0:
            raise ExportError(f"target: cpi {self.cpi}, max_share {self.max_share}, clock "
                              f"{self.clock_hz} Hz, flash_bytes {self.flash_bytes}, ram_bytes "
                              f"{self.ram_bytes}; expected 0 < cpi_min <= cpi_max <= 20, "
                              "0 < max_share <= 1, a finite clock > 0, memories > 0")


@dataclasses.dataclass(frozen=True)
class TargetTrajectory(Result):
    """One trajectory on the target: outputs against the host build and Python, its steps."""

    kind = "export_target_trajectory"
    check: TrajectoryCheck
    identical_to_host: bool
    max_abs_diff_host_Nm: float
    insn_max: int
    insn_p99: int
    insn_mean: float


@dataclasses.dataclass(frozen=True)
class TargetReport(Result):
    """What ``--verify --target`` measured on the emulated board."""

    kind = "export_target_report"
    target: Target
    precision: str
    controller: str
    compiler: str
    flags: tuple[str, ...]
    emulator: str
    sample_time_s: float
    trajectories: tuple[TargetTrajectory, ...]
    insn_max: int
    insn_p99: int
    share_of_period: tuple[float, float]
    flash_bytes: int
    ram_bytes: int
    state_bytes: int
    stack_bytes: int
    verdict: str
    messages: tuple[str, ...]

    @property
    def passed(self) -> bool:
        return self.verdict != "refuse"

    def table(self) -> str:
        """A plain-text table: outputs, instructions per step, budget, memories."""
        t = self.target
        lo, hi = self.share_of_period
        w = max([12, *(len(r.check.name) for r in self.trajectories)])
        lines = [f"{t.core} ({self.emulator}, {self.compiler}, {self.precision}): "
                 f"{self.controller} step",
                 f"{'trajectory':<{w}} {'samples':>8} {'= host':>7} {'err/range':>10} "
                 f"{'tol':>7} {'insn max':>9} {'insn p99':>9} {'insn mean':>10}"]
        for r in self.trajectories:
            c = r.check
            lines.append(f"{c.name:<{w}} {c.n_samples:>8d} {'bits' if r.identical_to_host else 'NO':>7} "
                         f"{c.relative_error:>10.2e} {c.tolerance:>7.0e} {r.insn_max:>9,d} "
                         f"{r.insn_p99:>9,d} {r.insn_mean:>10,.0f}")
        lines.append(f"worst step {self.insn_max:,d} instructions (p99 {self.insn_p99:,d}): "
                     f"{100 * lo:.1f}-{100 * hi:.1f} % of the {self.sample_time_s * 1e6:g} us "
                     f"period at CPI {t.cpi[0]:g}-{t.cpi[1]:g} and {t.clock_hz / 1e6:g} MHz "
                     f"(limit {100 * t.max_share:g} %)")
        lines.append(f"flash {self.flash_bytes:,d} B of {t.flash_bytes:,d}, RAM {self.ram_bytes:,d} B "
                     f"(state {self.state_bytes} B) of {t.ram_bytes:,d}, stack {self.stack_bytes} B")
        lines += [f"{self.verdict}: {m}" for m in self.messages]
        return "\n".join(lines)


def _missing_tools() -> list[str]:
    missing = []
    if shutil.which("arm-none-eabi-gcc") is None:
        missing.append("arm-none-eabi-gcc")
    else:
        spec = subprocess.run(["arm-none-eabi-gcc", "-print-file-name=rdimon.specs"],
                              capture_output=True, text=True).stdout.strip()
        if not os.path.isabs(spec):
            missing.append("newlib's rdimon.specs")
    if shutil.which("qemu-system-arm") is None:
        missing.append("qemu-system-arm")
    return missing


def tools_available() -> bool:
    """True when the cross compiler, newlib and QEMU are installed."""
    return not _missing_tools()


def require_tools() -> None:
    """ExportError (one line naming the Debian packages) when a tool is missing."""
    missing = _missing_tools()
    if missing:
        raise ExportError(f"--target: {', '.join(missing)} not found; install Debian's "
                          f"{', '.join(PACKAGES)} (apt-get install {' '.join(PACKAGES)})")


def _run(cmd, cwd: Path, what: str, timeout: float | None = None) -> str:
    try:
        proc = subprocess.run([str(c) for c in cmd], cwd=cwd, capture_output=True, text=True,
                              timeout=timeout)
    except subprocess.TimeoutExpired:
        raise ExportError(f"--target: {what} did not finish in {timeout:g} s") from None
    if proc.returncode != 0:
        raise ExportError(f"--target: {what} failed (exit {proc.returncode}) with "
                          f"{' '.join(str(c) for c in cmd[:12])}:\n"
                          f"{(proc.stderr or proc.stdout).strip()[:4000]}")
    return proc.stdout


def target_flags(target: Target, precision: str) -> tuple[str, ...]:
    """The flags every target object is compiled with."""
    return (*STRICT_FLAGS, *(FLOAT_FLAGS if precision == "float" else ()),
            *CORES[target.core]["flags"], *OPT_FLAGS)


def build_target(files: dict[str, str], workdir: Path, precision: str,
                 target: Target) -> dict:
    """Compile ``files`` for the target; link the harness and the size image.

    Returns ``{"elf", "mark", "flags", "flash_bytes", "ram_bytes"}``.
    """
    names = [c_name(n, "--target: file") for n in files]
    sources = [n for n in names if n.endswith(".c")]
    steps = [n for n in sources if n not in lawgen.GENERATED_SOURCES]
    if len(steps) != 1:
        raise ExportError(f"--target: expected the exporter's files with one .c step, found "
                          f"{', '.join(names)}")
    for name, text in files.items():
        (workdir / name).write_text(text, encoding="utf-8")
    header = c_name(steps[0][:-2] + ".h", "--target: source")
    env = _env(precision)
    for tmpl in ("rsea_target_main.c", "rsea_target_size.c"):
        (workdir / tmpl).write_text(env.get_template(tmpl + ".j2").render(
            controller_header=header), encoding="utf-8")
    flags = target_flags(target, precision)
    objects = []
    for src in [*sources, "rsea_target_main.c", "rsea_target_size.c"]:
        extra = lawgen.GENERATED_FLAGS if src in lawgen.GENERATED_SOURCES else ()
        _run(["arm-none-eabi-gcc", *flags, *extra, "-c", src, "-o", src[:-2] + ".o"], workdir,
             f"arm-none-eabi-gcc on {src}")
        objects.append(src[:-2] + ".o")
    law = objects[:-2]
    core = CORES[target.core]["flags"]
    _run(["arm-none-eabi-gcc", *core, "--specs=rdimon.specs", "-T", str(LINKER_SCRIPT),
          "-Wl,--gc-sections", *law, "rsea_target_main.o", "-o", "rsea_target.elf"], workdir,
         "linking the harness")
    _run(["arm-none-eabi-gcc", *core, "-nostdlib", "-nostartfiles", "-Wl,--gc-sections",
          "-Wl,-e,rsea_size_entry", *law, "rsea_target_size.o", "-lgcc", "-o", "rsea_size.elf"],
         workdir, "linking the size image")
    sizes = _section_sizes(_run(["arm-none-eabi-size", "-A", "rsea_size.elf"], workdir,
                                "arm-none-eabi-size"))
    flash = sum(v for k, v in sizes.items() if k in (".text", ".rodata", ".data")
                or k.startswith(".ARM"))
    ram = sizes.get(".data", 0) + sizes.get(".bss", 0)
    nm = _run(["arm-none-eabi-nm", "rsea_target.elf"], workdir, "arm-none-eabi-nm")
    mark = re.search(r"^([0-9a-fA-F]+) T rsea_target_mark$", nm, re.M)
    if mark is None:
        raise ExportError("--target: the harness has no rsea_target_mark symbol")
    return {"elf": workdir / "rsea_target.elf", "mark": int(mark.group(1), 16) & ~1,
            "flags": flags, "flash_bytes": flash, "ram_bytes": ram}


def _section_sizes(text: str) -> dict[str, int]:
    out = {}
    for line in text.splitlines():
        parts = line.split()
        if len(parts) >= 2 and parts[0].startswith(".") and parts[1].isdigit():
            out[parts[0]] = out.get(parts[0], 0) + int(parts[1])
    return out


def build_plugin(workdir: Path, compiler: str) -> Path:
    """The instruction-counting plugin, built with the host's C compiler."""
    so = workdir / "rsea_insn_count_plugin.so"
    _run([compiler, "-std=c99", "-O2", "-shared", "-fPIC", "-fvisibility=hidden",
          str(PLUGIN_SOURCE), "-o", so], workdir, "building the QEMU plugin")
    return so


def run_on_target(build: dict, plugin: Path, traj: Trajectory, workdir: Path,
                  target: Target) -> dict:
    """One trajectory in the emulator: ``{"u", "insn", "state_bytes", "stack_bytes"}``."""
    cols = [np.asarray(getattr(traj, c), dtype=np.float64) for c in Trajectory.COLUMNS]
    np.ascontiguousarray(np.stack(cols, axis=1), dtype="<f8").tofile(workdir / "rsea_target_in.bin")
    for f in ("rsea_target_out.bin", "rsea_target_meta.txt", "rsea_insn_counts.txt"):
        (workdir / f).unlink(missing_ok=True)
    counts = workdir / "rsea_insn_counts.txt"
    machine = CORES[target.core]["machine"]
    _run(["qemu-system-arm", "-M", machine, "-nographic", "-monitor", "none", "-serial", "none",
          "-semihosting-config", "enable=on,target=native",
          "-plugin", f"{plugin},mark={build['mark']:#x},out={counts}",
          "-kernel", build["elf"]], workdir, f"qemu-system-arm -M {machine} on '{traj.name}'",
         QEMU_TIMEOUT_S)
    u = np.fromfile(workdir / "rsea_target_out.bin", dtype="<f8")
    if u.size != traj.n_samples:
        raise ExportError(f"--target: the harness wrote {u.size} commands for '{traj.name}', "
                          f"expected {traj.n_samples}")
    meta = dict(line.split() for line in
                (workdir / "rsea_target_meta.txt").read_text().splitlines() if line.strip())
    lines = counts.read_text().split("\n")
    if not lines[1].startswith("overflow 0"):
        raise ExportError("--target: the instruction counter ran out of memory")
    marks = np.array([int(v) for v in lines[2:] if v.strip()], dtype=np.int64)
    if marks.size != 2 + 2 * traj.n_samples:
        raise ExportError(f"--target: {marks.size} marks counted for '{traj.name}', expected "
                          f"{2 + 2 * traj.n_samples}")
    overhead = marks[1] - marks[0]
    insn = marks[3::2] - marks[2::2] - overhead
    if int(meta["stack_words"]) >= int(meta["paint_words"]):
        raise ExportError(f"--target: the step used all {meta['paint_words']} painted stack words")
    return {"u": u, "insn": insn, "state_bytes": int(meta["state_bytes"]),
            "stack_bytes": 4 * int(meta["stack_words"])}


def _verdict(target: Target, shares, flash: int, ram: int, stack: int,
             checks) -> tuple[str, tuple[str, ...]]:
    refuse, warn = [], []
    lo, hi = shares
    if lo > target.max_share:
        refuse.append(f"the worst step takes {100 * lo:.1f} % of the period even at CPI "
                      f"{target.cpi[0]:g}, above the target's max_share {100 * target.max_share:g} %")
    elif hi > target.max_share:
        warn.append(f"at CPI {target.cpi[1]:g} the worst step takes {100 * hi:.1f} % of the "
                    f"period, above the target's max_share {100 * target.max_share:g} %")
    if flash > target.flash_bytes:
        refuse.append(f"flash {flash} B, above the target's {target.flash_bytes} B")
    if ram + stack > target.ram_bytes:
        refuse.append(f"RAM {ram} B + stack {stack} B, above the target's {target.ram_bytes} B")
    for c in checks:
        if not c.check.passed:
            refuse.append(f"'{c.check.name}': the target's command differs from Python by "
                          f"{c.check.relative_error:.3g} of its range (tolerance {c.check.tolerance:g})")
        if not c.identical_to_host:
            refuse.append(f"'{c.check.name}': the target's command differs from the host build "
                          f"of the same C by up to {c.max_abs_diff_host_Nm:.3g} N m")
    if refuse:
        return "refuse", tuple(refuse + warn)
    return ("warn", tuple(warn)) if warn else ("ok", ())


def verify_on_target(design: ControllerDesign, files: dict[str, str], precision: str,
                     target: Target | None = None,
                     trajectories: list[Trajectory] | None = None) -> TargetReport:
    """Run ``files`` (:func:`~.render.render_files`) on the emulated target (module docstring)."""
    require_tools()
    target = target or Target()
    trajs = builtin_trajectories(design) if trajectories is None else list(trajectories)
    if not trajs:
        raise ExportError("--target: no trajectory to run")
    with tempfile.TemporaryDirectory(prefix="rsea_target_") as tmp:
        tmp = Path(tmp)
        (tmp / "host").mkdir()
        (tmp / "arm").mkdir()
        exe, cc, _ = compile_step(files, tmp / "host", precision)
        build = build_target(files, tmp / "arm", precision, target)
        plugin = build_plugin(tmp, cc)
        results, all_insn, state, stack = [], [], 0, 0
        for tr in trajs:
            run = run_on_target(build, plugin, tr, tmp / "arm", target)
            host = run_c(exe, tr)
            same = bool(np.array_equal(run["u"].view(np.uint64), host.view(np.uint64)))
            insn = run["insn"]
            all_insn.append(insn)
            state, stack = run["state_bytes"], max(stack, run["stack_bytes"])
            results.append(TargetTrajectory(
                check=compare(design, tr, run["u"], precision), identical_to_host=same,
                max_abs_diff_host_Nm=float(np.max(np.abs(run["u"] - host))),
                insn_max=int(insn.max()), insn_p99=int(np.percentile(insn, 99, method="higher")),
                insn_mean=float(insn.mean())))
    insn = np.concatenate(all_insn)
    worst = int(insn.max())
    period = design.sample_time_s
    shares = tuple(float(worst * c / target.clock_hz / period) for c in target.cpi)
    verdict, messages = _verdict(target, shares, build["flash_bytes"], build["ram_bytes"], stack,
                                 results)
    return TargetReport(target=target, precision=precision, controller=design.controller,
                        compiler="arm-none-eabi-gcc", flags=build["flags"],
                        emulator=f"qemu-system-arm -M {CORES[target.core]['machine']}",
                        sample_time_s=float(period), trajectories=tuple(results),
                        insn_max=worst, insn_p99=int(np.percentile(insn, 99, method="higher")),
                        share_of_period=shares, flash_bytes=build["flash_bytes"],
                        ram_bytes=build["ram_bytes"], state_bytes=state, stack_bytes=stack,
                        verdict=verdict, messages=messages)


def target_from_config(config, core: str) -> Target:
    """The :class:`Target` for ``--target core``: the ``target`` section of a study's config
    (results.json's ``config``, validated by :class:`rsea_design.study.schema.TargetSection`
    when the study ran, checked again here) when it names that core, else the defaults."""
    if core not in CORES:
        raise ExportError(f"--target: found {core!r}, expected one of {', '.join(CORES)}")
    sec = config.get("target") if isinstance(config, dict) else None
    if not isinstance(sec, dict) or sec.get("core", core) != core:
        return Target(core=core)
    for key, value in sec.items():     # one field at a time: the error names it
        try:
            Target.from_dict({key: value})
        except (TypeError, ValueError) as err:
            raise ExportError(f"config.target.{key}: found {value!r:.60} "
                              f"({' '.join(str(err).split())[:200]})") from None
    return Target.from_dict(dict(sec))
