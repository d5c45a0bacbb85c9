"""A person on the bench: the knee moved by a body, not replayed as a position source.

The cRSEA's output is strapped to a limb; the limb is moved by the person's own knee torque,
and the actuator's torque acts on it through the strap ([TMECH12] sec. V, the walking test).

Body (knee flexion theta_L positive, torques positive in flexion; ``l`` = stance likelihood
l_ST from ground contact, 1 - l = l_SW)::

    I(l) ddtheta_L = tau_P + tau_strap - g(theta_L, l)
    I(l) = I_C
    g    = (1 - l) m_C g l_C sin(theta_L) - l m_B g l_T sin(theta_L / 2)

Swing: the shank-and-foot pendulum of [TMECH12] eq. 27 (I_C, m_C, l_C about the knee,
:func:`swing_torque`). Stance: the joint loaded through the body weight: the body but the
stance shank and foot, m_B = M - m_C, at the hip a thigh length l_T above the knee, the hip over
the ankle (the knee flexed by theta_L puts the weight l_T sin(theta_L/2) off the knee); the
weight's moment is static (the body's own acceleration, which the hip and ankle share, is left
out: the knee keeps the shank's inertia I_C).

Strap: the actuator's output (knee frame angle theta_H = theta_S / N_S, massless) is joined to
the limb by a cuff of stiffness k_c and damping b_c::

    tau_O = N_S k (theta_W - N_S theta_H) = k_c (theta_H - theta_L) + b_c (dtheta_H - dtheta_L)

and tau_strap = tau_O acts on the limb. Person: ``tau_P = tau_ID + K_h (theta_ref - theta_L) +
B_h (dtheta_ref - dtheta_L)`` (K_h, B_h blended by l from swing to stance values: in stance
they must exceed the body weight's negative stiffness m_B g l_T / 2), tau_ID the inverse dynamics of the recorded walk
(:func:`inverse_dynamics`): with a transparent actuator (tau_O = 0) the limb walks the record
exactly; with torque applied the person's own impedance holds it near the record.

Desired torque, online ([TMECH12] eqs. 24-28, the fictitious-gain method): from the quantized
output encoder theta_S (knee theta_S / N_S) and hip angle, ``tau_knee = l_SW tau_SW + l_ST
tau_ST`` (:func:`knee_torque_estimate`), the acceleration from a second-order filtered double
derivative (``derivative_filter_cutoff_rad_s``, damping 0.7), and tau_D = ((K - 1)/K) tau_knee,
K(s) = (s + a w_B)/(s + w_B) (:func:`fictitious_gain_tf`), both Tustin at the rig's sample time.

The person's parameters: ``rsea_design/data/person/*.yaml`` (segments from Winter's Table 4.1,
each value with its source or the reason it is assumed).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from pathlib import Path

import casadi as ca
import numpy as np
from scipy import signal
from scipy.interpolate import CubicSpline

from ..controller import torque_law
from ..errors import ConfigError, SimulationError
from ..io import Log
from ..limits import read_yaml
from ..models import crsea as _crsea
from ..models.friction import _is_symbolic
from ..resources import data_file
from ..results import Result
from .rig import RigSpec, default_rig, delay_line, lag_step, noise, quantizer, saturation
from .sim import firmware_design, run_steps

G = 9.81

#: the shipped person (``rsea_design/data/person/<name>.yaml``)
DEFAULT_PERSON = "winter_70kg"

_FRACTIONS = ("foot_mass_fraction", "leg_mass_fraction", "thigh_mass_fraction", "leg_length_fraction",
              "foot_length_fraction", "thigh_length_fraction", "leg_com_fraction", "thigh_com_fraction",
              "leg_gyration_fraction", "foot_gyration_fraction")
_VALUES = ("body_mass_kg", "height_m", "strap_stiffness_Nm_per_rad", "strap_damping_Nm_s_per_rad",
           "knee_stiffness_Nm_per_rad", "knee_damping_Nm_s_per_rad", "stance_knee_stiffness_Nm_per_rad",
           "stance_knee_damping_Nm_s_per_rad", "derivative_filter_cutoff_rad_s")


@dataclasses.dataclass(frozen=True)
class Segments:
    """Shank-foot (C) and thigh (U) parameters for the fictitious-gain torque [TMECH12]."""

    shank_foot_mass_kg: float
    shank_foot_com_m: float       # knee to centre of mass
    shank_foot_inertia_kg_m2: float  # about the knee
    thigh_mass_kg: float
    thigh_com_m: float            # hip to centre of mass
    shank_length_m: float = float("nan")   # knee to ankle
    thigh_length_m: float = float("nan")   # hip to knee


def _person_file(name_or_path: str | Path) -> Path:
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml"):
        if not p.is_file():
            raise ConfigError(f"person: {p}: file not found; expected a person file (.yaml)")
        return p
    f = data_file("person", f"{name_or_path}.yaml")
    if not f.is_file():
        raise ConfigError(f"person: found {name_or_path!r}, expected a person file (.yaml) or "
                          f"'{DEFAULT_PERSON}'")
    return f


@functools.lru_cache(maxsize=8)
def _read_values(path: str) -> tuple[str, dict[str, float]]:
    raw = read_yaml(path, "person file")
    vals = raw.get("values") if isinstance(raw, dict) else None
    if not isinstance(vals, dict):
        raise ConfigError(f"{path}: 'values': missing, expected a mapping of value, unit, source")
    out = {}
    for key in _FRACTIONS + _VALUES:
        v = vals.get(key)
        num = v.get("value") if isinstance(v, dict) else None
        if not isinstance(num, (int, float)) or isinstance(num, bool) or not math.isfinite(num) or num < 0:
            raise ConfigError(f"{path}: values.{key}.value: found {num!r}, expected a number >= 0")
        if not isinstance(v, dict) or not ("source" in v or "assumed" in v):
            raise ConfigError(f"{path}: values.{key}: expected a 'source:' or an 'assumed:' note")
        out[key] = float(num)
    for key in ("body_mass_kg", "height_m"):
        if not out[key] > 0:
            raise ConfigError(f"{path}: values.{key}.value: found {out[key]:g}, expected > 0")
    return str(raw.get("name", Path(path).stem)), out


def winter_segments(body_mass_kg: float, height_m: float, person_file: str | Path = DEFAULT_PERSON) -> Segments:
    """Segment parameters from Winter's anthropometric table (the fractions of ``person_file``).

    D. A. Winter, *Biomechanics and Motor Control of Human Movement*, 4th ed., Wiley 2009,
    Table 4.1: segment mass / body mass (foot 0.0145, leg 0.0465, thigh 0.100), segment
    length / height (leg 0.246 H, foot length 0.152 H, thigh 0.245 H), centre of mass from
    proximal end (leg 0.433, thigh 0.433), radius of gyration about the centre of mass
    (leg 0.302, foot 0.475). The foot is lumped at the ankle (0.246 H below the knee).

    >>> s = winter_segments(70.0, 1.75)
    >>> round(s.shank_foot_mass_kg, 3), round(s.thigh_mass_kg, 3)
    (4.27, 7.0)
    """
    _, f = _read_values(str(_person_file(person_file)))
    m_leg, m_foot = f["leg_mass_fraction"] * body_mass_kg, f["foot_mass_fraction"] * body_mass_kg
    m_thigh = f["thigh_mass_fraction"] * body_mass_kg
    l_leg, l_foot = f["leg_length_fraction"] * height_m, f["foot_length_fraction"] * height_m
    l_thigh = f["thigh_length_fraction"] * height_m
    c_leg = f["leg_com_fraction"] * l_leg
    m_c = m_leg + m_foot
    l_c = (m_leg * c_leg + m_foot * l_leg) / m_c
    i_leg = m_leg * ((f["leg_gyration_fraction"] * l_leg) ** 2 + c_leg ** 2)
    i_foot = m_foot * ((f["foot_gyration_fraction"] * l_foot) ** 2 + l_leg ** 2)
    return Segments(m_c, l_c, i_leg + i_foot, m_thigh, f["thigh_com_fraction"] * l_thigh,
                    l_leg, l_thigh)


@dataclasses.dataclass(frozen=True)
class Person(Result):
    """The person of the bench (module docstring), with the file it came from."""

    kind = "person"
    name: str
    source: str
    body_mass_kg: float
    height_m: float
    shank_foot_mass_kg: float
    shank_foot_com_m: float
    shank_foot_inertia_kg_m2: float
    thigh_mass_kg: float
    thigh_com_m: float
    shank_length_m: float
    thigh_length_m: float
    stance_mass_kg: float
    strap_stiffness_Nm_per_rad: float
    strap_damping_Nm_s_per_rad: float
    knee_stiffness_Nm_per_rad: float
    knee_damping_Nm_s_per_rad: float
    stance_knee_stiffness_Nm_per_rad: float
    stance_knee_damping_Nm_s_per_rad: float
    derivative_filter_cutoff_rad_s: float

    @property
    def segments(self) -> Segments:
        return Segments(self.shank_foot_mass_kg, self.shank_foot_com_m, self.shank_foot_inertia_kg_m2,
                        self.thigh_mass_kg, self.thigh_com_m)


def load_person(name_or_path: str | Path = DEFAULT_PERSON, **overrides: float) -> Person:
    """The person of a file (``rsea_design/data/person/<name>.yaml`` or a path); ``overrides``
    replace values (e.g. ``strap_stiffness_Nm_per_rad``).

    >>> p = load_person()
    >>> round(p.shank_foot_inertia_kg_m2, 3), round(p.stance_mass_kg, 2)
    (0.372, 65.73)
    """
    path = _person_file(name_or_path)
    name, v = _read_values(str(path))
    v = dict(v)
    for key, val in overrides.items():
        if key not in _VALUES:
            raise ConfigError(f"load_person: {key!r} is not a person value; expected one of {', '.join(_VALUES)}")
        v[key] = float(val)
    seg = winter_segments(v["body_mass_kg"], v["height_m"], path)
    return Person(name=name, source=str(path.name), body_mass_kg=v["body_mass_kg"], height_m=v["height_m"],
                  **dataclasses.asdict(seg),
                  stance_mass_kg=v["body_mass_kg"] - seg.shank_foot_mass_kg,
                  **{k: v[k] for k in _VALUES[2:]})


# --------------------------------------------------------------------------- the knee's torques

def _sin(*xs):
    return ca.sin if _is_symbolic(*xs) else np.sin


def swing_torque(theta, ddtheta, seg: Segments):
    """tau_SW = I_C ddtheta + m_C g l_C sin(theta) [N m] ([TMECH12] eq. 27)."""
    return seg.shank_foot_inertia_kg_m2 * ddtheta + seg.shank_foot_mass_kg * G * seg.shank_foot_com_m * _sin(theta)(theta)


def knee_torque_estimate(theta, ddtheta, theta_hip, l_st, seg: Segments):
    """[TMECH12]'s knee torque model: l_SW tau_SW + l_ST tau_ST, tau_ST = -m_U g l_U sin(theta_hip)."""
    tau_st = -seg.thigh_mass_kg * G * seg.thigh_com_m * _sin(theta_hip)(theta_hip)
    return (1 - l_st) * swing_torque(theta, ddtheta, seg) + l_st * tau_st


def fictitious_gain_tf(a: float = 1.5, w_b_rad_s: float = 20.0) -> tuple[list[float], list[float]]:
    """(K(s) - 1)/K(s) = (a - 1) w_B / (s + a w_B) for K(s) = (s + a w_B)/(s + w_B) [TMECH12]."""
    if not (a > 1 and w_b_rad_s > 0):
        raise ConfigError(f"fictitious gain: found a = {a!r}, w_B = {w_b_rad_s!r}; expected a > 1, w_B > 0")
    return [(a - 1) * w_b_rad_s], [1.0, a * w_b_rad_s]


def body_torque(theta, ddtheta, l_st, person: Person):
    """The torque the bench's knee needs to move (module docstring): I(l) ddtheta + g(theta, l)."""
    stance = (person.shank_foot_inertia_kg_m2 * ddtheta
              - person.stance_mass_kg * G * person.thigh_length_m * _sin(theta)(theta / 2))
    return (1 - l_st) * swing_torque(theta, ddtheta, person.segments) + l_st * stance


def inverse_dynamics(t, theta, l_st, person: Person) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(tau_ID, dtheta, ddtheta) of a recorded knee angle (cubic spline derivatives).

    >>> p = load_person(); t = np.linspace(0, 2, 801); th = 0.5 * np.sin(3 * t)
    >>> tau, _, dd = inverse_dynamics(t, th, np.zeros_like(t), p)
    >>> bool(np.allclose(dd[100:-100], -4.5 * np.sin(3 * t[100:-100]), atol=1e-3))
    True
    """
    sp = CubicSpline(np.asarray(t, float), np.asarray(theta, float))
    d, dd = sp(t, 1), sp(t, 2)
    return np.asarray(body_torque(np.asarray(theta, float), dd, np.asarray(l_st, float), person)), d, dd


# --------------------------------------------------------------------------- the sampled loop

def _tustin_ss(num, den, T: float):
    A, B, C, D, _ = signal.cont2discrete(signal.tf2ss(num, den), T, method="bilinear")
    return (ca.DM(np.atleast_2d(A)), ca.DM(np.atleast_2d(B)), ca.DM(np.atleast_2d(C)),
            ca.DM(np.atleast_2d(D)))


def _accel_tf(w_f: float) -> tuple[list[float], list[float]]:
    """w_f^2 s^2 / (s^2 + 1.4 w_f s + w_f^2): the filtered double derivative."""
    return [w_f * w_f, 0.0, 0.0], [1.0, 1.4 * w_f, w_f * w_f]


def person_loop_step(params, rig: RigSpec, person: Person, pid, q=None, mu=None, directional: bool = False,
                     a: float = 1.5, w_b_rad_s: float = 20.0, strap: bool = True) -> ca.Function:
    """The compiled sample step of the cRSEA on a person (module docstring).

    ``F(s, w) -> (s_next, y)``, ``w = (tau_ID, theta_ref, dtheta_ref, l_st, theta_hip, n_a,
    n_s)``; ``y = (tau_D, tau_O measured, tau_M command, theta_L, knee measured, tau_O, r,
    tau_P)``. ``strap = False`` disconnects the limb (the actuator transparent to it).
    """
    design = firmware_design(params, rig, pid, q)
    n_sec = torque_law.n_sections(design)
    law = torque_law.law_function(n_sec)
    p_law = ca.DM(torque_law.design_parameters(design))
    mu_ = rig.worm_mu_true if mu is None else mu
    p = _crsea.param_vector(params, mu=mu_, motor_friction=(rig.motor_friction_a1_Nm, rig.motor_friction_a2_Nm,
                                                             rig.motor_friction_a3_Nm_s_per_rad),
                            directional=directional)
    T, h = rig.sample_time_s, rig.substep_s
    motor = _crsea.step_function(h)
    lag, sat = lag_step(rig.current_lag_s, h), saturation(rig.torque_limit_Nm)
    qm, qs = quantizer(rig.encoder_counts_per_rev), quantizer(rig.output_encoder_counts_per_rev)
    nd = rig.whole_delay_samples()
    dl = delay_line(nd)
    ns, nw, ks = params.n_spur, params.n_worm, params.spring_k_Nm_per_rad
    ka = ns * ns * ks                                   # the actuator spring at the knee
    kc = person.strap_stiffness_Nm_per_rad if strap else 0.0
    bc = person.strap_damping_Nm_s_per_rad if strap else 0.0
    Aa, Ba, Ca, Da = _tustin_ss(*_accel_tf(person.derivative_filter_cutoff_rad_s), T)
    Al, Bl, Cl, Dl = _tustin_ss(*fictitious_gain_tf(a, w_b_rad_s), T)
    nc = len(torque_law.state_names(n_sec))
    nb = max(nd, 1)
    s = ca.SX.sym("s", 3 + nc + nb + 3 + 3)
    w = ca.SX.sym("w", 7)
    tau_id, th_ref, dth_ref, l_st, th_hip, n_a, n_s = (w[j] for j in range(7))
    x, cur, xc = s[0:2], s[2], s[3:3 + nc]
    buf = s[3 + nc:3 + nc + nb]
    th_l, om_l, th_h = s[3 + nc + nb], s[4 + nc + nb], s[5 + nc + nb]
    xa, xl = s[6 + nc + nb:8 + nc + nb], s[8 + nc + nb]
    # sensors: motor and output encoders; the hip angle quantized as the output encoder
    thm = qm(x[0] + n_a)
    ths = qs(ns * th_h + n_s)
    knee = ths / ns
    hip = qs(th_hip)
    # the online desired torque (fictitious gain)
    dd = ca.mtimes(Ca, xa) + Da * knee
    xa_next = ca.mtimes(Aa, xa) + Ba * knee
    tau_knee = knee_torque_estimate(knee, dd, hip, l_st, person.segments)
    tau_d = ca.mtimes(Cl, xl) + Dl * tau_knee
    xl_next = ca.mtimes(Al, xl) + Bl * tau_knee
    xc_next, u, tau_o_meas, r = law(xc, ca.vertcat(thm, thm / nw - ths, tau_d), p_law)
    u_app, buf_next = dl(buf, u)
    us = sat(u_app)
    # the body, the strap and the actuator, substep by substep
    k_h = (1 - l_st) * person.knee_stiffness_Nm_per_rad + l_st * person.stance_knee_stiffness_Nm_per_rad
    b_h = (1 - l_st) * person.knee_damping_Nm_s_per_rad + l_st * person.stance_knee_damping_Nm_s_per_rad
    ib = person.shank_foot_inertia_kg_m2
    xk, ik, thl, oml, thh = x, cur, th_l, om_l, th_h
    for _ in range(int(rig.plant_substeps)):
        ik = lag(ik, us)
        xk = motor(xk, ik, ns * thh, p)
        thh = (bc * thh / h + bc * oml + ka * xk[0] / (nw * ns) + kc * thl) / (bc / h + ka + kc)
        tau_o = ka * (xk[0] / (nw * ns) - thh)
        tau_p = tau_id + k_h * (th_ref - thl) + b_h * (dth_ref - oml)
        acc = (tau_p + (tau_o if strap else 0.0) - (body_torque(thl, 0.0, l_st, person))) / ib
        oml = oml + h * acc
        thl = thl + h * oml
    s_next = ca.vertcat(xk, ik, xc_next, buf_next, thl, oml, thh, xa_next, xl_next)
    y = ca.vertcat(tau_d, tau_o_meas, u, th_l, knee, tau_o, r, tau_p)
    return ca.Function("person_loop_step", [s, w], [s_next, y], ["s", "w"], ["s_next", "y"])


def simulate_person_walk(params, t, theta_ref, theta_hip, l_st, person: Person | None = None,
                         rig: RigSpec | None = None, pid=None, q=None, mu=None, directional: bool = False,
                         a: float = 1.5, w_b_rad_s: float = 20.0, strap: bool = True, seed: int = 0) -> Log:
    """The cRSEA's torque loop on a person walking a recorded knee angle (module docstring).

    ``t`` is the rig's sample grid (step = the rig's sample time); ``theta_ref`` [rad] the
    recorded knee, ``theta_hip`` [rad] the recorded hip, ``l_st`` the stance likelihood from
    contact; ``q`` = (num_z, den_z) the discrete Q(z) or None (PID alone); ``mu`` the worm
    friction of the plant (default the rig's), ``directional`` its two directions
    (:func:`rsea_design.models.worm.worm_load_terms`).

    Returns a Log with ``t``, ``tau_d``, ``tau_o`` (measured), ``tau_o_true``, ``tau_m``,
    ``theta_ref``, ``theta_l`` (the limb), ``theta_h`` (measured knee), ``l_st``, ``tau_p``, ``r``.
    """
    rig = default_rig("crsea") if rig is None else rig
    person = load_person() if person is None else person
    t = np.asarray(t, float)
    n = t.size
    if n < 10 or abs(float(t[1] - t[0]) - rig.sample_time_s) > 1e-9 * rig.sample_time_s + 1e-12:
        raise ConfigError(f"simulate_person_walk: t: expected >= 10 samples {rig.sample_time_s:g} s apart "
                          f"(the rig's sample time); found {n} samples")
    cols = [np.asarray(c, float).ravel() for c in (theta_ref, theta_hip, l_st)]
    if any(c.size != n or not np.all(np.isfinite(c)) for c in cols):
        raise ConfigError(f"simulate_person_walk: theta_ref, theta_hip, l_st: expected {n} finite samples each")
    th_ref, th_hip, lst = cols
    pid = (params.pid_kp, params.pid_ki, params.pid_kd) if pid is None else pid
    tau_id, dth, _ = inverse_dynamics(t, th_ref, lst, person)
    step = person_loop_step(params, rig, person, pid, q, mu, directional, a, w_b_rad_s, strap)
    nz = noise(rig, n, seed)
    W = np.vstack([tau_id, th_ref, dth, lst, th_hip, nz["angle"], nz["angle_out"]])
    s0 = np.zeros(step.size1_in(0))
    nc = step.size1_in(0) - 3 - max(rig.whole_delay_samples(), 1) - 6
    i = 3 + nc + max(rig.whole_delay_samples(), 1)
    s0[0] = th_ref[0] * params.n_spur * params.n_worm          # the spring relaxed
    s0[i], s0[i + 1], s0[i + 2] = th_ref[0], dth[0], th_ref[0]
    _, Y = run_steps(step, s0, W)
    if np.max(np.abs(Y[5])) > 100.0:
        raise SimulationError(f"simulate_person_walk: the loop went unstable (|tau_O| reached "
                              f"{np.max(np.abs(Y[5])):.3g} N m)")
    return Log(columns={"t": t, "tau_d": Y[0], "tau_o": Y[1], "tau_o_true": Y[5], "tau_m": Y[2],
                        "theta_ref": th_ref, "theta_l": Y[3], "theta_h": Y[4], "l_st": lst,
                        "tau_p": Y[7], "r": Y[6]},
               metadata={"actuator": params.name, "person": person.name, "seed": str(seed)},
               source="bench:person_walk")
