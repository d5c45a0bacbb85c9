# A person on the bench (rsea_design.bench.person): the subject of [TMECH12]'s walking test.
# Every value: value, unit, and either `source:` (where it is printed) or `assumed:` (why).
# Segment fractions: D. A. Winter, Biomechanics and Motor Control of Human Movement, 4th ed.,
# Wiley 2009, Table 4.1 (segment mass / body mass, segment length / height, centre of mass from
# the proximal end and radius of gyration about it, both / segment length).
name: winter_70kg
citation: "D. A. Winter, Biomechanics and Motor Control of Human Movement, 4th ed., Wiley 2009, Table 4.1"
values:
  body_mass_kg: {value: 70.0, unit: kg, source: "[TMECH12] sec. V: a 70 kg subject"}
  height_m: {value: 1.75, unit: m, assumed: "Not printed; a typical adult height for 70 kg."}
  foot_mass_fraction: {value: 0.0145, unit: "1", source: "Winter 2009 Table 4.1, foot"}
  leg_mass_fraction: {value: 0.0465, unit: "1", source: "Winter 2009 Table 4.1, leg (shank)"}
  thigh_mass_fraction: {value: 0.100, unit: "1", source: "Winter 2009 Table 4.1, thigh"}
  leg_length_fraction: {value: 0.246, unit: "1", source: "Winter 2009 Fig. 4.1, knee to ankle 0.246 H"}
  foot_length_fraction: {value: 0.152, unit: "1", source: "Winter 2009 Fig. 4.1, foot length 0.152 H"}
  thigh_length_fraction: {value: 0.245, unit: "1", source: "Winter 2009 Fig. 4.1, hip to knee 0.245 H"}
  leg_com_fraction: {value: 0.433, unit: "1", source: "Winter 2009 Table 4.1, leg, centre of mass from the proximal end"}
  thigh_com_fraction: {value: 0.433, unit: "1", source: "Winter 2009 Table 4.1, thigh, centre of mass from the proximal end"}
  leg_gyration_fraction: {value: 0.302, unit: "1", source: "Winter 2009 Table 4.1, leg, radius of gyration about the centre of mass"}
  foot_gyration_fraction: {value: 0.475, unit: "1", source: "Winter 2009 Table 4.1, foot, radius of gyration about the centre of mass"}
  strap_stiffness_Nm_per_rad:
    value: 300.0
    unit: N m/rad
    assumed: >-
      Not printed; the cuff and strap between the actuator's output and the shank, as a
      rotational spring at the knee. Soft tissue under a strapped cuff gives a few hundred
      N m/rad at the knee; 300 puts it in series with the actuator's N_S^2 k = 432 N m/rad.
  strap_damping_Nm_s_per_rad:
    value: 1.0
    unit: N m s/rad
    assumed: "Not printed; the soft tissue's damping (a strap time constant b/(k_strap + N_S^2 k) of 1.4 ms)."
  knee_stiffness_Nm_per_rad:
    value: 20.0
    unit: N m/rad
    assumed: >-
      Not printed; the person holds the recorded walk with an impedance about it (reflexes and
      co-contraction) on top of the inverse-dynamics torque: a swing-phase knee stiffness of
      tens of N m/rad.
  knee_damping_Nm_s_per_rad:
    value: 1.0
    unit: N m s/rad
    assumed: "Not printed; with the stiffness above, the swing shank (I_C about 0.3 kg m^2) near critically damped."
  stance_knee_stiffness_Nm_per_rad:
    value: 300.0
    unit: N m/rad
    assumed: >-
      Not printed; the stance knee's quasi-stiffness, 2 to 6 N m/rad per kg of body mass in
      walking (Shamaei, Sawicki, Dollar, PLoS ONE 8(3):e59993, 2013): about 4.3 N m/rad/kg. It
      must exceed the body weight's negative stiffness m_B g l_T / 2 = 139 N m/rad.
  stance_knee_damping_Nm_s_per_rad:
    value: 5.0
    unit: N m s/rad
    assumed: "Not printed; a stance knee damping of a few N m s/rad."
  derivative_filter_cutoff_rad_s:
    value: 100.0
    unit: rad/s
    assumed: >-
      Not printed; the bandwidth of the online knee acceleration estimate from the quantized
      output encoder (second order, damping 0.7) that the fictitious-gain torque needs; far
      above the walk (about 5.6 rad/s a stride), far below the 4 kHz sampling.
