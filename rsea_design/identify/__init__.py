"""Identification: friction, inertia, spring constant and FRFs from logs.

Each estimator returns a frozen :class:`~rsea_design.results.Result` with the
estimate, its standard error, fit diagnostics and the data to draw the fit:

======================================  ===============================================
:func:`identify_friction`               friction a1, a2, a3 and inertia from a friction
                                        test (``"simulation"`` error or ``"regression"``)
:func:`fit_friction_map_files`          bias/Coulomb/viscous (+ Stribeck) from a
                                        steady-state friction map (EPOS runs)
:func:`identify_inertia`                extended inertia I_E from an open-loop log / FRF
:func:`fit_two_mass`                    rigid body x anti-resonance/resonance pair
:func:`identify_spring`                 spring constant k and linearity
:func:`sine_dwell_frf`, :func:`h1_frf`,  FRF estimation (sine dwell, Welch H1,
:func:`periodic_frf`                    periodic multisine per period)
======================================  ===============================================
"""

from .. import lazy_names

__all__, __getattr__, __dir__ = lazy_names(globals(), {
    "frf_from_file_or_log h1_frf mean_periodic_frf periodic_frf sine_dwell_frf": "frf",
    "FrictionFit friction_regression friction_simulation identify_friction": "friction",
    "FrictionMapFit RunPrediction StribeckFit fit_friction_map fit_friction_map_files "
    "predict_files predict_runs": "friction_map",
    "InertiaFit TwoMassFit fit_inertia fit_two_mass identify_inertia identify_two_mass": "inertia",
    "SpringFit identify_spring": "spring"})
