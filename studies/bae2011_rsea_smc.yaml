# Sliding-mode torque control of the RSEA of [JMD11] with gait-phase boundary layers,
# optimized on a real walk (NONAN GaitPrint, healthy young adult, right knee) and checked on a
# second walk (healthy middle-aged) that the tuning does not use.
# The study helper adds identify/report/export sections; the smc stage reads only
# `actuator` and `smc`.
actuator:
  type: rsea
  params: bae2011_rsea

smc:
  gait:
    file: ../data/real/gait/gaitprint/healthy_young.csv
    held_out_file: ../data/real/gait/gaitprint/healthy_middle.csv
    side: rt
    duration_s: 15.0          # 13 strides of the young walk; metrics after skip_s
    skip_s: 1.0
    body_mass_kg: 66.3        # 650 N, the body weight of [JMD11]'s experiment
    grf_fraction: 0.05        # [JMD11]: stance above 5 % of body weight
  desired:
    method: profile           # [JMD11] Fig. 8 shape
    # a few N m, as [JMD11] assists: its bench test commands a 1 rad spring deflection
    # (5 N m with the assumed k = 5 N m/rad); 0.5-1 N m left the spring nearly undeflected and
    # every error an order of magnitude below Table 2. At 3 N m the motor command peaks at
    # 11.7 N m on the young walk; on the faster middle-aged walk it touches the 15 N m limit
    # (0.4 % of the samples at Phi = 3 rad/s).
    profile: {stance_flexion_Nm: 2.0, swing_flexion_Nm: 3.0, swing_extension_Nm: 3.0}
  controller:
    lambda_per_s: 50.0
    eta_rad_s2: 20.0
    gain: bound               # Slotine & Li bound over the +- ranges below
    uncertainty: {a1: 0.2, a2: 0.2, a3: 0.2, inertia: 0.2, k: 0.1}
    speed_filter_hz: 50.0
    # the knee acceleration is the double difference of a 4096-count encoder: at 30 Hz its
    # estimate error is quantization noise, the same in both phases (28 / 26 rad/s^2 RMS in
    # swing / stance, measured on the young walk); at 10 Hz it is 21 / 15 rad/s^2, lag in swing
    knee_accel_filter_hz: 10.0
    sign_width_rad_s: 0.3
  layers:
    phi_min_rad_s: 0.2
    phi_max_rad_s: 5.0
    transition_min_s: 0.02
    transition_max_s: 0.2
    shape: smoothstep
    # [JMD11] orders Phi_SW < Phi_ST; on this bench thin layers chatter more in swing than in
    # stance at every layer (0.0045 vs 0.0032 N m at Phi = 1 rad/s: the sticking motor damps the
    # sampled loop's limit cycle in stance), so the limit binds in swing and the optimum is
    # nearly a fixed layer; the order is left to the optimizer (rsea_design.smc.design docs).
    swing_thinner: false
  rig:                        # default_rig("rsea") of rsea_design.bench, with:
    plant_substeps: 10        # plant at 10 kHz
    plant_scale: {inertia: 1.15}   # the true inertia 15 % above the controller's model
    seed: 0
  cost:
    form: constrained
    # a design requirement, not a perception threshold (no figure for knee-torque ripple at
    # 20-100 Hz is in the seed papers): well under half of what plain sgn SMC gives on this
    # bench (0.011-0.015 N m, both walks), and above the ripple of thick layers on the faster
    # walk (0.0044 N m at Phi = 5 rad/s), so that both walks have feasible layers
    chatter_limit_Nm: 0.005
    error_swing: 1.0
    error_stance: 1.0
    cutoff_hz: 20.0
  optimizer:
    grid_phi: 7
    grid_transition: 3
    max_evaluations: 40
    verify_grid_phi: 10
    verify_grid_transition: 2
    threads: 2
  # [JMD11]'s own experiments beside the optimizer's (rsea_design.smc.protocol): Table 2 as the
  # paper ran it (sec. 4.2: the fixed layer's width kept in stance, the swing width thinned),
  # Fig. 6's 1 rad, 1 Hz sine test, and the walk slowed to the paper's 1.5 km/h. [JMD11] prints
  # neither width: Phi_F = 3.5 rad/s chatters at most 0.0027 N m in either phase on the young
  # walk (half the cost's limit: a chatter-free fixed layer, as the paper's hand choice was), and
  # a swing thinned by 30 % still chatters under 0.0031 N m there.
  protocol:
    phi_fixed_rad_s: 3.5
    swing_ratio: 0.7
    transition_s: 0.1
    speed_km_h: 1.5
    sine_amplitude_rad: 1.0
    sine_frequency_hz: 1.0

# --- sections added by the study helper (the smc stage above is the smc helper's) ---
name: bae2011_rsea_smc
description: >-
  RSEA [JMD11]: friction identified from the bench friction test, then the gait-phase boundary
  layers of the sliding-mode torque controller optimized on a real walk, compared with Table 2,
  and the firmware header of the SMC.
identify:
  friction:
    log: ../data/logs/friction.csv   # bench friction test of the RSEA (truth: [JMD11] Table 1)
    method: regression               # Savitzky-Golay + least squares
    use_in_design: true              # the SMC's model uses the identified a1, a2, a3 and inertia
report:
  title: "RSEA [JMD11]: gait-phase sliding-mode control, from bench friction test to firmware"
export:
  header: rsea_smc_gains.h
  source: rsea_smc_controller.c
  precision: float
  controller: smc
