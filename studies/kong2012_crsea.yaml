# The compact RSEA of Kong, Bae & Tomizuka [TMECH12], from bench logs to firmware:
# identification (open-loop inertia FRF, spring test) and closed-loop FRFs of the PID loop
# (sine dwell at 0.2 to 1.0 N m) -> uncertainty weight W(s) -> PID by pole placement
# (p1 = p2 = 10 rad/s, K_P = 5) + Q(s) optimized under |W Q| <= -15 dB -> discretization at
# the parameter set's 0.25 ms (4 kHz, the bench rig's; pole-zero matching) -> Monte Carlo on
# the bench -> report -> C header.
# The verification plant is the identified one: the worm friction mu follows from the measured
# effective inertia (plant stage; on the bench, default_rig("crsea"), the ideal worm mu = 0, and
# the identified inertia is I_E within its standard error); the discrete closed-loop check, the
# Monte Carlo range and the export's stability check all use it. (At 1 kHz the paper's PID is
# unstable with an ideal worm: default_rig("crsea_1khz") needs mu = 0.2; data/logs/README.md.)
# (Friction: the real 60:1 worm-drive map of TRO 2021; the RSEA's bench friction test is in bae2011_rsea_smc.)
# Paths are relative to this file. Run: rsea-design run studies/kong2012_crsea.yaml --out DIR
name: kong2012_crsea
description: >-
  Compact RSEA [TMECH12] on the virtual bench: identification, uncertainty weight, PID + Q
  synthesis (third-order Q) at a 15 dB robust-stability margin, discretization, Monte Carlo, firmware header.
actuator:
  type: crsea
  params: kong2012_crsea
identify:
  friction:
    # The bench has no friction test of the cRSEA; the real steady-state friction map of a
    # 60:1 worm drive on a Maxon motor (TRO 2021, data/real/friction/tro2021/SOURCE.md) stands
    # in: bias, Coulomb, viscous (+ Stribeck when it pays). Not fed into the design.
    log: ../data/real/friction/tro2021/driveNo3/steady_state/0.096kg
    use_in_design: false
  inertia:
    log: ../data/logs/inertia.csv      # open-loop multisine, tau_m -> theta_m [TMECH12 Fig. 8]
  spring:
    log: ../data/logs/spring.csv       # load cell against encoder deflection [TMECH12 Fig. 4]
  frf:
    logs:
      - ../data/logs/closed_loop_frf_0.2Nm.csv
      - ../data/logs/closed_loop_frf_0.4Nm.csv
      - ../data/logs/closed_loop_frf_0.6Nm.csv
      - ../data/logs/closed_loop_frf_0.8Nm.csv
      - ../data/logs/closed_loop_frf_1.0Nm.csv
uncertainty:
  nominal: 1            # G_nom = 1, as the paper: W Delta = G_RO - 1
  order: auto
  margin_db: 0.0
synthesis:
  pid: {method: poles, poles_rad_s: [10, 10], kp: 5.0}
  # order 3: at the same 15 dB margin (verified on W and pointwise on the FRFs) its -3 dB
  # bandwidth is about 81 rad/s against the paper's 50 rad/s (order 2 gets 50.4 rad/s under W)
  q_filter: {source: optimize, order: 3, margin_db: 15.0, band_rad_s: [0.1, 30.0], starts: 6}
  discretization: {sample_time_s: 0.00025, method: matched}   # the bench rig's 4 kHz
  # The paper's PID on the nominal bench (its drive: no delay, 50 us current loop) is barely
  # stable: broken at the motor command, its sampled loop has a gain margin of 2.16 dB, a phase
  # margin of 3.8 deg, a delay margin of 0.12 samples (30 us) and a peak sensitivity of 24.2 dB
  # (discrete_check, worst over the mu grid). The defaults (1 sample, 6 dB, 30 deg, 6 dB) would
  # refuse it; this study reproduces the paper, so its targets are the paper PID's margins,
  # stated here. Do not flash this design on a drive with any transport delay: use
  # pid: {method: optimize} with the drive stated (the defaults then hold).
  margins: {delay_margin_samples: 0.1, gain_margin_db: 2.0, phase_margin_deg: 3.0, peak_sensitivity_db: 25.0}
  compare_paper_q: true
analysis:
  monte_carlo:
    samples: 200
    seed: 0
    # worm friction mu: not set, so the range starts at the mu identified from the open-loop
    # inertia (plant stage: I_eff = I_ww/(N_W A(mu)) + I_M) and goes 0.1 up (lubricant, cold,
    # wear raise it); set worm_friction_mu: [lo, hi] to override.
    ie_scale: [0.8, 1.2]               # +-20 % error of the controller's I_E
    # 0.2 to 1.2 x the rig's 50 us current loop (the 1 kHz rig's range was 0.2 to 1.2 x its
    # 0.1 ms). On the ideal worm an I_E overestimated by more than about 10 % at a 50 us lag
    # makes the cancellation exceed the plant's inertia: the Monte Carlo says how often.
    current_lag_s: [1.0e-5, 6.0e-5]
    friction_scale: [0.5, 2.0]
  # [TMECH12]'s walking test with a person on the bench (rsea_design.analysis.walking): the
  # PID alone, with the paper's Q and with ours, the same PID gains, on the recorded walk at the
  # treadmill pace; the worm self-locking (mu = 1.4 tan(6 deg) = 0.147) in its two directions;
  # the desired torque by the fictitious-gain method from the quantized angles (Figs. 11, 14-16).
  walking_test:
    person: winter_70kg
    duration_s: 60.0
executor:
  kind: local
  max_workers: 2
report:
  title: "Compact RSEA [TMECH12]: from bench logs to firmware"
export:
  header: rsea_gains.h
  source: rsea_controller.c
  precision: float
  controller: torque_loop
