# How `rsea-design import csv LOG --mapping THIS_FILE --out OUT.csv` reads your logger's file.
# One mapping per kind of file your logger writes; copy it per experiment and edit.
# Each column converts as  SI = sign * scale * unit_factor * (raw - offset)
#   units: time s, ms, us | torque N m, mN m, N mm | angle rad, deg, rev, counts (give
#   counts_per_rev) | speed rad/s, deg/s, rpm | current A, mA | force N, kgf | 1
# Signs (the toolkit's convention, docs/guide/your-actuator.md): tau_m > 0 turns theta_m
# positive; tau_o > 0 when the spring deflects positive; theta_h knee flexion positive.
format: rsea-design-import-mapping/1
experiment: friction        # friction, inertia, spring, closed_loop_frf, walking or other
skip_lines: 1               # lines before the header row (your logger's preamble)
# delimiter: ","            # ",", ";", "tab" or "whitespace"; default: found from the header
time: {column: time_ms, unit: ms}      # or, with no time column:  time: {rate_hz: 1000}
columns:
  tau_m: {column: motor_cmd_mNm, unit: mN m}
  theta_m: {column: enc_motor_counts, unit: counts, counts_per_rev: 4096, sign: -1}
  # tau_o: {column: spring_torque_mNm, unit: mN m, offset: 12.5}   # offset in the file's unit
  # theta_h: {column: knee_deg, unit: deg}
metadata:                   # written into the log; the identification reads these
  rig_sample_time_s: 0.001  # the controller's sample time [s]
  rig_delay_samples: 1      # samples from command to applied torque (if you know it)
  rig_current_lag_s: 0.001  # the current loop's time constant [s] (if you know it)
