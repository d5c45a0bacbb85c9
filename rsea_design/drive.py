"""The drive the firmware runs on: sample time, transport delay, current loop, encoders, filters.

A design is only as good as the loop that will run: the controller computed from the sample at
``k`` reaches the motor ``delay_samples`` samples later (computation, bus, PWM update; one
sample on most boards), through a current loop of time constant ``current_lag_s``, with the
encoders' resolution, the amplifier's torque limit and the firmware's derivative and
acceleration filters. :class:`Drive` states them, each with its provenance
(``measured: ...``, ``datasheet: ...``, ``assumed: ...``, or ``stated: ...`` for a value given
for one run by a study key or a command-line flag).

A parameter-set file states it in a ``drive:`` section, each entry as in ``values:``::

    drive:
      delay_samples: {value: 1, unit: samples, measured: "scope: ADC trigger to PWM update"}
      current_lag_s: {value: 2.0e-4, unit: s, datasheet: "amplifier current loop 800 Hz"}

``sample_time_s`` and ``encoder_counts_per_rev`` are the set's ``values`` of those names (one
copy; the drive section does not repeat them), and the torque limit is the motor's
(``motor_stall_torque_Nm`` of a cRSEA, ``motor_torque_limit_Nm`` of an RSEA) unless the
section states the amplifier's. A value the file does not give is a conservative assumption
(:data:`DEFAULTS`: one sample of delay, not zero; a 0.2 ms current loop, not an ideal one),
marked ``assumed:`` with the reason; :meth:`Drive.assumed_fields` lists them and the study's
actuator stage reports them.

>>> d = default_drive(1e-3, 4096.0, 15.0)
>>> d.delay_samples, d.current_lag_s, d.assumed_fields()[1:3]
(1.0, 0.0002, ('delay_samples', 'current_lag_s'))
>>> d.whole_delay_samples()
1
>>> d.override("--delay-samples", delay_samples=1.5).provenance["delay_samples"]
'stated: --delay-samples'
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Mapping

from .errors import ConfigError, did_you_mean
from .results import Result

#: the provenance kinds of a drive value in a parameter-set file (``stated`` is a value given
#: for one run: a study key or a command-line flag)
FILE_PROVENANCE = ("measured", "datasheet", "assumed")
PROVENANCE = (*FILE_PROVENANCE, "stated")

#: the drive's fields, their units and what a value must be
FIELDS: dict[str, tuple[str, str]] = {
    "sample_time_s": ("s", "> 0"),
    "delay_samples": ("samples", ">= 0 (fractional allowed)"),
    "current_lag_s": ("s", ">= 0"),
    "encoder_counts_per_rev": ("counts/rev", "> 0"),
    "output_encoder_counts_per_rev": ("counts/rev", "> 0"),
    "torque_limit_Nm": ("N m", "> 0"),
    "derivative_filter_cutoff_rad_s": ("rad/s", "> 0 (inf: no filter)"),
    "accel_filter_cutoff_rad_s": ("rad/s", "> 0"),
}

#: the parameter set's ``values`` that feed the drive (not repeated in its ``drive:`` section)
FROM_VALUES = ("sample_time_s", "encoder_counts_per_rev")

#: the conservative assumptions for a value nobody stated: (value, reason)
DEFAULTS: dict[str, tuple[float, str]] = {
    "delay_samples": (1.0, "not stated; one sample of transport delay (the command computed from "
                           "the sample at k is applied at k + 1, as on most boards), the "
                           "conservative default, not zero: state drive.delay_samples"),
    "current_lag_s": (2e-4, "not stated; a 0.2 ms first-order current loop (an 800 Hz servo "
                            "amplifier, slower than most), the conservative default, not an ideal "
                            "one: state drive.current_lag_s"),
    "derivative_filter_cutoff_rad_s": (3000.0, "not stated; the bench firmware's 3000 rad/s "
                                               "first-order low-pass of the derivative term"),
    "accel_filter_cutoff_rad_s": (3000.0, "not stated; the bench firmware's 3000 rad/s low-pass "
                                          "of the acceleration estimate, at most pi/(4T) at the "
                                          "firmware's sample time"),
}


@dataclasses.dataclass(frozen=True)
class Drive(Result):
    """The drive a controller runs on (see the module docstring); ``provenance`` names the
    source of every field (``measured: ...``, ``datasheet: ...``, ``assumed: ...`` or
    ``stated: ...``)."""

    kind = "drive"
    sample_time_s: float
    #: transport delay from the measurement to the applied command [samples], fractional allowed
    delay_samples: float
    current_lag_s: float
    encoder_counts_per_rev: float
    output_encoder_counts_per_rev: float
    torque_limit_Nm: float
    derivative_filter_cutoff_rad_s: float
    accel_filter_cutoff_rad_s: float
    provenance: dict[str, str]

    def __post_init__(self):
        for name in FIELDS:
            object.__setattr__(self, name, check_value(name, getattr(self, name), "drive"))
        missing = [n for n in FIELDS if n not in self.provenance]
        if missing:
            raise ConfigError(f"drive.provenance: missing {', '.join(missing)}")
        for name, text in self.provenance.items():
            kind = str(text).split(":", 1)[0]
            if kind not in PROVENANCE or ":" not in str(text):
                raise ConfigError(f"drive.provenance.{name}: found {text!r}, expected "
                                  f"'<kind>: <where>' with kind one of {', '.join(PROVENANCE)}")

    def assumed_fields(self) -> tuple[str, ...]:
        """The fields whose value is an assumption (provenance ``assumed: ...``), in order."""
        return tuple(n for n in FIELDS if self.provenance[n].startswith("assumed:"))

    def is_assumed(self, name: str) -> bool:
        """Whether ``name``'s value is an assumption."""
        return self.provenance[name].startswith("assumed:")

    def whole_delay_samples(self) -> int:
        """The delay as whole samples (ConfigError for a fractional one: the bench's delay line
        holds whole samples)."""
        if self.delay_samples != int(self.delay_samples):
            raise ConfigError(f"drive.delay_samples: found {self.delay_samples:g}, expected whole "
                              "samples here (the bench simulates whole samples of delay; the "
                              "sampled-loop analysis takes a fractional one)")
        return int(self.delay_samples)

    def override(self, where: str, **values: float) -> "Drive":
        """A copy with some values given for one run (provenance ``stated: <where>``);
        None values are left as they are."""
        given = {k: v for k, v in values.items() if v is not None}
        unknown = [k for k in given if k not in FIELDS]
        if unknown:
            raise ConfigError(f"{where}: unknown drive field {unknown[0]!r}"
                              f"{did_you_mean(unknown[0], list(FIELDS))}; expected one of "
                              f"{', '.join(FIELDS)}")
        if not given:
            return self
        prov = dict(self.provenance)
        for k in given:
            prov[k] = f"stated: {where}"
        return dataclasses.replace(self, provenance=prov, **{k: float(v) for k, v in given.items()})

    def summary(self) -> str:
        """One line: the delay and the current lag, each marked when it is assumed.

        >>> default_drive(1e-3, 4096.0, 2.0).summary()
        'delay 1 samples (assumed), current lag 0.0002 s (assumed)'
        """
        def mark(name):
            return " (assumed)" if self.is_assumed(name) else ""
        return (f"delay {self.delay_samples:g} samples{mark('delay_samples')}, current lag "
                f"{self.current_lag_s:g} s{mark('current_lag_s')}")


def check_value(name: str, v: Any, where: str) -> float:
    """``v`` as the float of drive field ``name``; ConfigError (naming ``where.name``) when it is
    out of range."""
    ok = isinstance(v, (int, float)) and not isinstance(v, bool) and not math.isnan(v)
    if ok:
        v = float(v)
        if name == "derivative_filter_cutoff_rad_s":
            ok = v > 0
        elif name in ("delay_samples", "current_lag_s"):
            ok = math.isfinite(v) and v >= 0
        else:
            ok = math.isfinite(v) and v > 0
    if not ok:
        raise ConfigError(f"{where}.{name}: found {v!r}, expected {FIELDS[name][1]}")
    return float(v)


def default_drive(sample_time_s: float, encoder_counts_per_rev: float, torque_limit_Nm: float,
                  provenance: Mapping[str, str] | None = None) -> Drive:
    """The drive of a parameter set that states none: its sample time, encoder and torque
    limit (``provenance`` says where each comes from), the rest :data:`DEFAULTS`."""
    return parse_drive({}, {"sample_time_s": sample_time_s,
                            "encoder_counts_per_rev": encoder_counts_per_rev,
                            "torque_limit_Nm": torque_limit_Nm}, provenance or {}, "drive")


def _entry(where: str, name: str, entry: Any) -> tuple[float, str]:
    if not isinstance(entry, Mapping) or "value" not in entry or "unit" not in entry:
        raise ConfigError(f"{where}.{name}: expected a mapping with value, unit and one of "
                          f"{', '.join(FILE_PROVENANCE)}")
    kinds = [k for k in FILE_PROVENANCE if entry.get(k)]
    extra = [k for k in entry if k not in ("value", "unit", *FILE_PROVENANCE)]
    if extra:
        raise ConfigError(f"{where}.{name}.{extra[0]}: unknown key{did_you_mean(str(extra[0]), ['value', 'unit', *FILE_PROVENANCE])}; "
                          f"expected value, unit and one of {', '.join(FILE_PROVENANCE)}")
    if len(kinds) != 1:
        raise ConfigError(f"{where}.{name}: found {'no' if not kinds else ' and '.join(kinds)} "
                          f"provenance, expected exactly one of {', '.join(FILE_PROVENANCE)} "
                          "(with where the value comes from)")
    v = entry["value"]
    if v == ".inf" or v == "inf":
        v = math.inf
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ConfigError(f"{where}.{name}.value: found {v!r}, expected a number")
    unit = str(entry["unit"])
    if unit != FIELDS[name][0]:
        raise ConfigError(f"{where}.{name}.unit: found {unit!r}, expected {FIELDS[name][0]!r}")
    return check_value(name, v, where), f"{kinds[0]}: {' '.join(str(entry[kinds[0]]).split())}"


def parse_drive(section: Any, fed: Mapping[str, float], fed_provenance: Mapping[str, str],
                where: str) -> Drive:
    """The :class:`Drive` of a parameter set's ``drive:`` section (None or {}: none stated).

    ``fed``: values the set gives elsewhere (``sample_time_s``, ``encoder_counts_per_rev``, the
    motor's ``torque_limit_Nm``) with their ``fed_provenance``; ``where`` names the section in
    errors (``<file>: drive``).
    """
    section = {} if section is None else section
    if not isinstance(section, Mapping):
        raise ConfigError(f"{where}: expected a mapping of drive values ({', '.join(FIELDS)})")
    for name in section:
        if name not in FIELDS:
            raise ConfigError(f"{where}.{name}: unknown drive value{did_you_mean(str(name), list(FIELDS))}; "
                              f"expected one of {', '.join(n for n in FIELDS if n not in FROM_VALUES)}")
        if name in FROM_VALUES:
            raise ConfigError(f"{where}.{name}: is the parameter set's values.{name} (one copy); "
                              f"expected it under values:, not under drive:")
    kw: dict[str, float] = {}
    prov: dict[str, str] = {}
    for name in FIELDS:
        if name in section:
            kw[name], prov[name] = _entry(where, name, section[name])
        elif name in fed:
            kw[name] = float(fed[name])
            prov[name] = fed_provenance.get(name) or f"assumed: the parameter set's {name}"
        elif name == "output_encoder_counts_per_rev":
            kw[name] = kw["encoder_counts_per_rev"]
            prov[name] = "assumed: not stated; the motor encoder's resolution"
        elif name in DEFAULTS:
            kw[name], reason = DEFAULTS[name]
            prov[name] = f"assumed: {reason}"
        else:
            raise ConfigError(f"{where}: missing {name}")
    return Drive(provenance=prov, **kw)
