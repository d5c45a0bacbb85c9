# The new user's 1 kHz compact RSEA of issue 22 (worm 30, spur 4, k = 25 N m/rad,
# I_E = 6.2e-5 kg m^2). No drive: section, as a user who states nothing about the drive:
# the conservative default (one sample of delay, 0.2 ms current lag) applies.
# The other values are kong2012_crsea's (rsea-design init's template), marked assumed.
name: compact1khz
model: crsea
citation: 'issue 22: a new user''s compact RSEA (test actuator)'
values:
  n_worm:
    value: 30.0
    unit: '1'
    source: 'issue 22: the new user''s compact RSEA, worm 30'
  n_spur:
    value: 4.0
    unit: '1'
    source: 'issue 22: spur 4'
  extended_inertia_kg_m2:
    value: 6.2e-05
    unit: kg m^2
    source: 'issue 22: I_E = 6.2e-5 kg m^2'
  motor_inertia_kg_m2:
    value: 1.2e-05
    unit: kg m^2
    assumed: a small motor's rotor, 1.2e-5 kg m^2 (test choice)
  worm_wheel_inertia_kg_m2:
    value: 0.045000000000000005
    unit: kg m^2
    assumed: I_ww = (I_E - I_M) N_W^2, so that I_E = I_ww/N_W^2 + I_M
  spring_k_Nm_per_rad:
    value: 25.0
    unit: N m/rad
    source: 'issue 22: k = 25 N m/rad'
  worm_angle_rad:
    value: 1.4660765717
    unit: rad
    assumed: template value from the shipped set kong2012_crsea (assumed there); measure it on your actuator
      or replace it, and give its `source:`
  worm_radius_ratio:
    value: 3.1531270572191947
    unit: '1'
    assumed: r_ww/r_wg = N_W / tan(phi), so that A(phi, 0) = N_W = 30
  worm_friction_mu:
    value: 0.0
    unit: '1'
    assumed: template value from the shipped set kong2012_crsea (assumed there); measure it on your actuator
      or replace it, and give its `source:`
  motor_torque_constant_Nm_per_A:
    value: 0.0302
    unit: N m/A
    assumed: template value from the shipped set kong2012_crsea (assumed there); measure it on your actuator
      or replace it, and give its `source:`
  motor_continuous_torque_Nm:
    value: 0.181
    unit: N m
    assumed: 'template value from the shipped set kong2012_crsea ([TMECH12] Maxon RE40: max continuous
      torque 0.181 N m); measure it on your actuator or replace it, and give its `source:`'
  motor_stall_torque_Nm:
    value: 2.29
    unit: N m
    assumed: 'template value from the shipped set kong2012_crsea ([TMECH12] Maxon RE40: stall torque 2.290
      N m); measure it on your actuator or replace it, and give its `source:`'
  motor_max_speed_rad_s:
    value: 858.7
    unit: rad/s
    assumed: 'template value from the shipped set kong2012_crsea ([TMECH12] Maxon RE40: max continuous
      speed 8200 rpm); measure it on your actuator or replace it, and give its `source:`'
  output_torque_range_Nm:
    value: 10.0
    unit: N m
    assumed: template value from the shipped set kong2012_crsea ([TMECH12] design range of assistive torque
      +-10 N m); measure it on your actuator or replace it, and give its `source:`
  pid_kp:
    value: 5.0
    unit: '1'
    assumed: template value from the shipped set kong2012_crsea ([TMECH12] K_P = 5); measure it on your
      actuator or replace it, and give its `source:`
  pid_kd:
    value: 0.251
    unit: s
    assumed: template value from the shipped set kong2012_crsea ([TMECH12] K_D = 0.251 (p1 = p2 = 10 rad/s));
      measure it on your actuator or replace it, and give its `source:`
  pid_ki:
    value: 25.1
    unit: 1/s
    assumed: template value from the shipped set kong2012_crsea ([TMECH12] K_I = 25.1); measure it on
      your actuator or replace it, and give its `source:`
  sample_time_s:
    value: 0.001
    unit: s
    source: 'issue 22: a 1 kHz controller'
  encoder_counts_per_rev:
    value: 65536
    unit: counts/rev
    assumed: template value from the shipped set kong2012_crsea (assumed there); measure it on your actuator
      or replace it, and give its `source:`
