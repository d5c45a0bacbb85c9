# How much torque-loop bandwidth does each dB of robust-stability margin cost? [TMECH12]
# The bench's closed-loop FRFs -> W(s) once; then, per grid point, Q(s) optimized at that
# margin and order (with the paper's PID), verified on a dense grid and on the measured FRFs,
# and a small Monte Carlo on the bench at that point's worm friction mu.
# Each point is an independent job run by the executor (local processes here; set
# executor.kind: dask and an address to run it on a cluster). Small enough for a few minutes.
name: sweep_margin
description: >-
  Sweep of the robust-stability margin and the order of Q(s) for the compact RSEA [TMECH12]:
  bandwidth of Q and verified margin against the required margin.
actuator:
  type: crsea
  params: kong2012_crsea
identify:
  inertia:
    log: ../data/logs/inertia.csv      # the plant's worm friction mu, identified (plant stage)
  frf:
    logs:
      - ../data/logs/closed_loop_frf_0.2Nm.csv
      - ../data/logs/closed_loop_frf_0.4Nm.csv
      - ../data/logs/closed_loop_frf_0.6Nm.csv
      - ../data/logs/closed_loop_frf_0.8Nm.csv
      - ../data/logs/closed_loop_frf_1.0Nm.csv
uncertainty:
  nominal: 1
  order: 4
synthesis:
  pid: {method: poles, poles_rad_s: [10, 10], kp: 5.0}
  q_filter: {source: optimize, order: 2, margin_db: 15.0, starts: 3}
  discretization: {method: matched}   # at the parameter set's sample time (4 kHz, the bench's)
  # the paper's PID has these margins on the bench's drive (studies/kong2012_crsea.yaml)
  margins: {delay_margin_samples: 0.1, gain_margin_db: 2.0, phase_margin_deg: 3.0, peak_sensitivity_db: 25.0}
  compare_paper_q: true
analysis:
  monte_carlo: {samples: 8, seed: 0, sine_s: 1.0, walking_s: 2.0}
sweep:
  parameters:
    synthesis.q_filter.margin_db: [10.0, 15.0, 20.0]
    synthesis.q_filter.order: [2, 3]
    # the Monte Carlo's mu pinned to each value: the bench's ideal worm (mu = 0) and a worm
    # with friction (default_rig("crsea_1khz") has 0.2; data/logs/README.md)
    bench.worm_mu_true: [0.0, 0.2]
executor:
  kind: local
  max_workers: 2
report:
  title: "Margin sweep: bandwidth of Q(s) against the robust-stability margin [TMECH12]"
