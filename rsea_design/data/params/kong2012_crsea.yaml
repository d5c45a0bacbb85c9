# Compact RSEA of Kong, Bae & Tomizuka, IEEE/ASME Trans. Mechatronics 17(2):288-297 (2012) [TMECH12].
# Every value: value, unit, and either `source:` (where the paper prints it) or
# `assumed:` (why this value, when the paper does not print one).
name: kong2012_crsea
model: crsea
citation: "K. Kong, J. Bae, M. Tomizuka, IEEE/ASME Trans. Mechatronics 17(2):288-297, 2012, doi:10.1109/TMECH.2010.2100046"
values:
  n_worm:
    value: 10.0
    unit: "1"
    source: "[TMECH12] worm gear reduction N_W = 10"
  n_spur:
    value: 6.0
    unit: "1"
    source: "[TMECH12] spur gears N_S = 6 (15:90 teeth)"
  extended_inertia_kg_m2:
    value: 4.255e-4
    unit: kg m^2
    source: "[TMECH12] open-loop FRF fit 1/(I_E s^2), Fig. 8: I_E = 4.255e-4 kg m^2"
  motor_inertia_kg_m2:
    value: 1.42e-5
    unit: kg m^2
    assumed: "Not printed; rotor inertia of the Maxon RE40 (142 g cm^2, Maxon datasheet)."
  worm_wheel_inertia_kg_m2:
    value: 0.04113
    unit: kg m^2
    assumed: >-
      Not printed; chosen so that I_E = I_ww / N_W^2 + I_M = 4.255e-4 kg m^2 holds with the
      assumed rotor inertia: I_ww = (4.255e-4 - 1.42e-5) * 100. NOT PHYSICAL, kept so that the
      bench gives the paper's I_E: a bronze worm wheel of 3 cm radius and 1 cm face has about
      1e-4 kg m^2 (I_ww / N_W^2 = 1e-6, a few % of the rotor's 1.42e-5), and 0.041 kg m^2 would
      take a 3 cm disc of about 90 kg. The paper's I_E = 4.255e-4 is 30 x the rotor: its tau_M
      is likely in amplifier units (a current command: J / K_t = 1.5e-5 / 0.0302 = 5.0e-4
      kg m^2 per (N m/A), near the printed value), which the paper does not state. The plant
      stage's mu-from-inertia inherits this value (a larger I_ww gives a larger mu per excess).
  spring_k_Nm_per_rad:
    value: 12.0
    unit: N m/rad
    assumed: >-
      Spring-side constant (tau_O = N_S k (theta_W - theta_S)); its value is in the paper's
      Table I, not in the text we have. 12 N m/rad puts the full spring-side torque of
      1.67 N m at 0.14 rad of deflection, a usual travel for a compact torsional spring.
  worm_angle_rad:
    value: 1.4660765717
    unit: rad
    assumed: >-
      Not printed. 84 deg (a 6 deg lead angle, common for a single-start worm that is still
      back-drivable). Above 45 deg, A(phi, mu) falls as mu grows, as their Fig. 6 shows.
  worm_radius_ratio:
    value: 1.0510423527
    unit: "1"
    assumed: "r_ww / r_wg chosen so that A(phi, 0) = (r_ww/r_wg) tan(phi) = N_W = 10 with phi = 84 deg."
  worm_friction_mu:
    value: 0.0
    unit: "1"
    assumed: >-
      Nominal design value: the paper's control law uses 1/(N_S N_W), i.e. A = N_W, mu = 0.
      The bench's true mu differs (see the bench rig settings). [TMECH12] sec. I: the worm "is
      self-locked when rotated from the load side", which needs mu >= tan(lead) = 1/tan(phi) =
      0.105 at phi = 84 deg (rsea_design.models.worm.lock_friction); the walking test
      (analysis.walking) runs such a worm (1.4 x that, 0.147) with its two directions. mu moves
      with the lubricant and temperature: a range of 0.1 to 0.2 is usual for steel on bronze.
  motor_torque_constant_Nm_per_A:
    value: 0.0302
    unit: N m/A
    assumed: "Not printed; Maxon RE40 150 W, 24 V winding: 30.2 mN m/A (datasheet)."
  motor_continuous_torque_Nm:
    value: 0.181
    unit: N m
    source: "[TMECH12] Maxon RE40: max continuous torque 0.181 N m"
  motor_stall_torque_Nm:
    value: 2.29
    unit: N m
    source: "[TMECH12] Maxon RE40: stall torque 2.290 N m"
  motor_max_speed_rad_s:
    value: 858.7
    unit: rad/s
    source: "[TMECH12] Maxon RE40: max continuous speed 8200 rpm"
  output_torque_range_Nm:
    value: 10.0
    unit: N m
    source: "[TMECH12] design range of assistive torque +-10 N m"
  pid_kp:
    value: 5.0
    unit: "1"
    source: "[TMECH12] K_P = 5"
  pid_kd:
    value: 0.251
    unit: s
    source: "[TMECH12] K_D = 0.251 (p1 = p2 = 10 rad/s)"
  pid_ki:
    value: 25.1
    unit: 1/s
    source: "[TMECH12] K_I = 25.1"
  sample_time_s:
    value: 0.00025
    unit: s
    assumed: "Not printed; 4 kHz, the slowest rate at which the paper's PID (K_D = 0.251) is stable on its nominal sampled plant with a gain margin of 2 (benchmarks/search_crsea_rig.py: K_D N_S k T/(N_W I_E) = 1.06 < 1.6; every 1 and 2 kHz candidate fails); within reach of the Stellaris LM3S8962 (50 MHz Cortex-M3). The earlier assumption, 1 kHz, left that PID unstable (|z| = 1.18): default_rig('crsea_1khz')."
  encoder_counts_per_rev:
    value: 65536
    unit: counts/rev
    assumed: "Not printed; 16-bit encoders (65536 counts/rev) on the motor and the spur gear, as on the nominal bench (default_rig('crsea'), benchmarks/search_crsea_rig.py). At 4 kHz one count of the motor encoder through the inertia cancellation (c_I I_E / T^2 of a 2 pi/counts step) is 0.66 N m at 65536 counts, 21 N m at a 500-line quadrature encoder's 2000: with 2000 the command chatters between its limits (96 % of a walk clamped; measured with export --verify's closed loop)."
# The drive the firmware runs on (rsea_design/drive.py). The paper prints none of these: each is
# the shipped bench's (default_rig('crsea') takes them from here), chosen by
# benchmarks/search_crsea_rig.py so that the paper's printed figures hold together. The sample
# time, the motor encoder and the torque limit (values.motor_stall_torque_Nm) come from values.
drive:
  delay_samples:
    value: 0
    unit: samples
    assumed: "Not printed; no transport delay beyond the zero-order hold (the command computed from the sample at k is applied within that sample), the shipped bench's. A board that applies it at k + 1 has 1: state it."
  current_lag_s:
    value: 5.0e-5
    unit: s
    assumed: "Not printed; a 50 us first-order current loop (a 3.2 kHz servo amplifier, e.g. a Maxon ESCON/EPOS current loop), the shipped bench's."
  output_encoder_counts_per_rev:
    value: 65536
    unit: counts/rev
    assumed: "Not printed; a 16-bit encoder on the small spur gear, as on the motor (the shipped bench's)."
  derivative_filter_cutoff_rad_s:
    value: 3000.0
    unit: rad/s
    assumed: "Not printed; a 3000 rad/s first-order low-pass of the derivative term (benchmarks/search_crsea_rig.py: x2.27 linear gain margin at the 50 us current loop; 1000 rad/s gives x1.72)."
  accel_filter_cutoff_rad_s:
    value: 3000.0
    unit: rad/s
    assumed: "Not printed; a 3000 rad/s low-pass (damping 0.7) of the motor encoder's double difference, the shipped bench's (0.24 pi/T at 4 kHz)."
