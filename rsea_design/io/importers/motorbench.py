"""Motor-bench multisine CSV (flexible coupling, FdiTools example, 2500 Hz).

Columns ``time_s``, ``iq_ref_A`` (the multisine reference), ``iq_meas_A`` (measured
q-axis current: the FRF input), ``theta_motor_rad``, ``theta_load_rad`` (raw sign:
minus it is the load output). Output ``t`` [s], ``i_m`` [A] (measured current) and
``theta_m`` [rad]: the motor angle (``output="motor"``) or minus the load angle
(``output="load"``). The load angle is not a knee angle, so it is never ``theta_h``.
Metadata carries the excitation: ``period_samples: 2500``, ``excited_lines_hz: 11..250``
(1 Hz spacing), ``drop_last_period: true`` (the last sample of the record is 0).
"""

from __future__ import annotations

from pathlib import Path

from ...errors import InputError
from ..logs import Log
from ._common import check_choice, parse_table, provenance, read_text, require_columns

FORMAT = ("a motor-bench multisine CSV: header 'time_s,iq_ref_A,iq_meas_A,theta_motor_rad,"
          "theta_load_rad'")
CONCATENATES = False
OPTIONS = ("output",)
OUTPUTS = {"motor": "motor", "load": "load"}
PERIOD_SAMPLES = 2500


def sniff(lines: list[str]) -> bool:
    """True when the header looks like the motor-bench multisine CSV."""
    return bool(lines) and lines[0].startswith("time_s,") and "iq_meas_A" in lines[0]


def read(path: str | Path, output: str = "motor") -> Log:
    """Read the bench CSV into ``t``, ``i_m``, ``theta_m``.

    Parameters
    ----------
    path : str or Path
    output : {"motor", "load"}
        Which angle becomes ``theta_m``: the motor encoder, or minus the load encoder.

    Returns
    -------
    Log
    """
    path = Path(path)
    output = check_choice(path, "output", output, OUTPUTS)
    lines = read_text(path, FORMAT).splitlines()
    names = [c.strip() for c in lines[0].split(",")]
    need = ["time_s", "iq_meas_A", "theta_motor_rad", "theta_load_rad"]
    if names[0] != "time_s":
        raise InputError(f"{path}: not a motor-bench multisine CSV (header starts "
                         f"{lines[0][:50]!r}); expected {FORMAT}")
    require_columns(path, dict.fromkeys(names), need, "motor-bench multisine CSV")
    cols = parse_table(path, lines[1:], 2, names, ",")
    theta = cols["theta_motor_rad"] if output == "motor" else -cols["theta_load_rad"]
    meta = {"importer": "motorbench", "source_file": str(path), **provenance(path),
            "input": "i_m", "output": "theta_m", "output_angle": output,
            "conversions": ("t [s] = time_s; i_m [A] = iq_meas_A (measured q-axis current); "
                            + ("theta_m [rad] = theta_motor_rad (motor encoder)"
                               if output == "motor" else "theta_m [rad] = -theta_load_rad (load encoder, sign flipped "
                                    "as the source documents)")),
            "period_samples": str(PERIOD_SAMPLES), "excited_lines_hz": "11..250",
            "excited_line_spacing_hz": "1", "drop_last_period": "true",
            "excitation": "Schroeder multisine on iq_ref_A, 20 periods of 1 s"}
    return Log(columns={"t": cols["time_s"], "i_m": cols["iq_meas_A"], "theta_m": theta},
               metadata=meta, source=str(path))
