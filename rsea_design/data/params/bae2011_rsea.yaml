# RSEA of Bae, Kong & Tomizuka, ASME J. Medical Devices 5(3) 031010 (2011) [JMD11].
# Every value: value, unit, and either `source:` (where the paper prints it) or
# `assumed:` (why this value, when the paper does not print one).
# All quantities are on the output side of the gearing, as in the paper's eq. (1):
#   I_M ddtheta_M = tau_M + k (theta_H - theta_M) - tau_res
name: bae2011_rsea
model: rsea
citation: "J. Bae, K. Kong, M. Tomizuka, ASME J. Med. Devices 5(3) 031010, 2011, doi:10.1115/1.4004793"
values:
  friction_a1_Nm:
    value: 1.509
    unit: N m
    source: "[JMD11] Table 1 (bias term a1)"
  friction_a2_Nm:
    value: 0.9572
    unit: N m
    source: "[JMD11] Table 1 (Coulomb term a2)"
  friction_a3_Nm_s_per_rad:
    value: 0.1414
    unit: N m s/rad
    source: "[JMD11] Table 1 (viscous term a3)"
  inertia_kg_m2:
    value: 0.02
    unit: kg m^2
    assumed: >-
      Not printed. A geared DC motor reflected through a ~50:1 reduction (rotor ~8e-6 kg m^2
      times 2500) gives about 0.02 kg m^2 on the output side; with a3 = 0.1414 this is a
      mechanical time constant of 0.14 s, a plausible geared actuator.
  spring_k_Nm_per_rad:
    value: 5.0
    unit: N m/rad
    assumed: >-
      Not printed. The bench test commands a 1 rad spring deflection, so the spring is soft;
      5 N m/rad gives 5 N m at that deflection, in the range of knee assistance torques, and
      puts the motor-spring mode at sqrt(k/I_M) = 15.8 rad/s (2.5 Hz), above gait motion.
  motor_torque_limit_Nm:
    value: 15.0
    unit: N m
    assumed: >-
      Not printed. Output-side peak torque of the geared motor, three times the 5 N m of the
      1 rad bench test so that the sliding-mode gain has headroom over friction (a1 + a2 = 2.5 N m).
  sample_time_s:
    value: 0.001
    unit: s
    assumed: "Not printed; 1 kHz is the usual rate of such embedded controllers (seed-papers.md section 1)."
  encoder_counts_per_rev:
    value: 4096
    unit: counts/rev
    assumed: "Not printed; a 1024-line quadrature encoder (4096 counts) on the output side."
  stance_grf_fraction:
    value: 0.05
    unit: "1"
    source: "[JMD11] phase detection: stance when the summed ground contact force exceeds 5 % of body weight"
  body_weight_N:
    value: 650.0
    unit: N
    source: "[JMD11] experiment: body weight about 650 N"
# The drive the firmware runs on (rsea_design/drive.py). The paper prints none of these: each is
# the shipped bench's (default_rig('rsea') takes them from here). The sample time, the motor
# encoder and the torque limit (values.motor_torque_limit_Nm) come from values.
drive:
  delay_samples:
    value: 1
    unit: samples
    assumed: "Not printed; one sample of transport delay (the command computed from the sample at k is applied at k + 1), as on most 1 kHz boards."
  current_lag_s:
    value: 1.0e-3
    unit: s
    assumed: "Not printed; a 1 ms first-order current loop of a geared DC motor's amplifier (a slow one: the sliding mode must survive it)."
  output_encoder_counts_per_rev:
    value: 4096
    unit: counts/rev
    assumed: "Not printed; a 1024-line quadrature encoder (4096 counts) on the knee side, as on the motor."
  derivative_filter_cutoff_rad_s:
    value: 200.0
    unit: rad/s
    assumed: "Not printed; a 200 rad/s first-order low-pass of a derivative term, the shipped bench's (the sliding mode filters its own speeds: smc speed filter)."
  accel_filter_cutoff_rad_s:
    value: 200.0
    unit: rad/s
    assumed: "Not printed; a 200 rad/s low-pass of the encoder's double difference, the shipped bench's."
