# Is [JMD11]'s gait-phase ordering (Phi_SW < Phi_ST) a matter of gearhead backlash?
# On the default bench (no play) the optimum of bae2011_rsea_smc.yaml is nearly a fixed layer:
# thin layers chatter more in swing. With a play between the motor side and an output shaft,
# the shaft rattles while the desired torque is zero (65 % of stance in the Fig. 8 profile) and
# stance becomes the chattering phase. This sweep asks how robust that is: play 0.25 / 0.5 /
# 1 deg x output-shaft inertia x mesh damping x the two GaitPrint walks (36 SMC designs, a
# few minutes on 2 cores). The report's sweep figure places every point against [JMD11] Table 2.
# The SMC model uses the parameter set's friction (no identification), as the smc CLI does.
name: sweep_smc_backlash
description: >-
  Sweep of gearhead backlash (play, output-shaft inertia, mesh damping) and walk for the RSEA
  sliding-mode controller [JMD11]: where does the gait-phase layer cut the swing error as in
  Table 2?
actuator:
  type: rsea
  params: bae2011_rsea
smc:
  gait: {file: ../data/real/gait/gaitprint/healthy_young.csv, held_out_file: null, side: rt, duration_s: 15.0,
    skip_s: 1.0, body_mass_kg: 66.3, grf_fraction: 0.05}
  desired:
    method: profile
    profile: {stance_flexion_Nm: 2.0, swing_flexion_Nm: 3.0, swing_extension_Nm: 3.0}
  controller:
    lambda_per_s: 50.0
    eta_rad_s2: 20.0
    gain: bound
    uncertainty: {a1: 0.2, a2: 0.2, a3: 0.2, inertia: 0.2, k: 0.1}
    speed_filter_hz: 50.0
    knee_accel_filter_hz: 10.0
    sign_width_rad_s: 0.3
  layers: {phi_min_rad_s: 0.2, phi_max_rad_s: 5.0, transition_min_s: 0.02, transition_max_s: 0.2, shape: smoothstep,
    swing_thinner: false}
  rig:
    plant_substeps: 10
    plant_scale: {inertia: 1.15}
    seed: 0
  cost: {form: constrained, chatter_limit_Nm: 0.005, error_swing: 1.0, error_stance: 1.0, cutoff_hz: 20.0}
  optimizer: {grid_phi: 7, grid_transition: 3, max_evaluations: 40, verify_grid_phi: 10, verify_grid_transition: 2,
    threads: 1}
sweep:
  parameters:
    smc.rig.backlash_rad: [0.0043633, 0.0087266, 0.0174533]   # 0.25, 0.5, 1 deg
    smc.rig.output_inertia_kg_m2: [2.0e-4, 5.0e-4, 1.0e-3]
    smc.rig.gear_damping_ratio: [0.1, 0.5]
    smc.gait.file: [../data/real/gait/gaitprint/healthy_young.csv, ../data/real/gait/gaitprint/healthy_middle.csv]
executor:
  kind: local
  max_workers: 2
report:
  title: "Backlash sweep: where the gait-phase layer reproduces [JMD11] Table 2"
