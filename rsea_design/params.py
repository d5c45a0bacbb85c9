"""Named parameter sets (package data ``rsea_design/data/params/*.yaml``) as frozen dataclasses.

A parameter-set file has ``name``, ``model`` (``rsea`` or ``crsea``), ``citation``
and ``values``: each value a mapping with ``value``, ``unit`` and either
``source`` (where the paper prints it) or ``assumed`` (the reasoning, when the
paper does not). :func:`load_params` returns the typed set for the model:
:class:`RseaParams` [JMD11] or :class:`CrseaParams` [TMECH12].

An optional ``drive:`` section states the drive the firmware runs on (transport delay,
current-loop lag, encoders, torque limit, filters; :mod:`rsea_design.drive`), each entry with
``value``, ``unit`` and one of ``measured``, ``datasheet``, ``assumed``; ``values.sample_time_s``
and ``values.encoder_counts_per_rev`` feed it, and what nobody states is a conservative
assumption (one sample of delay, a 0.2 ms current loop), marked ``assumed:``.

>>> p = load_params("bae2011_rsea")
>>> p.friction_a1_Nm
1.509
>>> p.provenance("friction_a1_Nm")
'[JMD11] Table 1 (bias term a1)'
>>> p.drive.delay_samples, p.drive.current_lag_s
(1.0, 0.001)
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, Union

import yaml

from .drive import Drive, parse_drive
from .errors import ConfigError, did_you_mean, yaml_problem
from .limits import MAX_YAML_BYTES, bounded_yaml, read_input_text
from .resources import data_file
from .results import Result

#: folder of the shipped parameter sets
PARAMS_DIR = data_file("params")


@dataclasses.dataclass(frozen=True)
class ParamSource(Result):
    """Where one parameter value comes from."""

    unit: str
    source: str = ""
    assumed: str = ""


@dataclasses.dataclass(frozen=True)
class _ParamsBase(Result):
    name: str
    citation: str
    sources: dict[str, ParamSource]
    #: where the set comes from: ``shipped set '<name>'``, ``file '<file name>'`` or what made
    #: it (an identification); results record the whole set, so nothing has to find it again
    origin: str = dataclasses.field(default="", kw_only=True)
    #: the drive the firmware runs on (:mod:`rsea_design.drive`); None: the set's values and the
    #: conservative assumptions (filled in on construction, so it is never None on an object)
    drive: Drive | None = dataclasses.field(default=None, kw_only=True)

    def __post_init__(self):
        if self.drive is None:
            object.__setattr__(self, "drive", parse_drive(
                {}, self.drive_inputs(), self._drive_provenance(), f"parameter set '{self.name}': drive"))

    def drive_inputs(self) -> dict[str, float]:
        """The values of the set that feed its drive: sample time, encoder, the motor's torque
        limit (:data:`DRIVE_TORQUE_LIMIT`)."""
        return {"sample_time_s": self.sample_time_s, "encoder_counts_per_rev": self.encoder_counts_per_rev,
                "torque_limit_Nm": getattr(self, DRIVE_TORQUE_LIMIT[type(self).kind])}

    def _drive_provenance(self) -> dict[str, str]:
        out = {}
        for name, field in (("sample_time_s", "sample_time_s"),
                            ("encoder_counts_per_rev", "encoder_counts_per_rev"),
                            ("torque_limit_Nm", DRIVE_TORQUE_LIMIT[type(self).kind])):
            s = self.sources.get(field)
            if s is None:
                continue
            text = " ".join((s.source or s.assumed).split())
            out[name] = f"{'datasheet' if s.source else 'assumed'}: values.{field}: {text}"
        return out

    def with_drive(self, where: str, **values: float):
        """A copy whose drive has some values given for one run (``stated: <where>``)."""
        return dataclasses.replace(self, drive=self.drive.override(where, **values))

    def provenance(self, field: str) -> str:
        """The source of ``field``, or ``'assumed: ...'`` when the paper does not print it."""
        s = self.sources[field]
        return s.source if s.source else f"assumed: {s.assumed}"

    def replace(self, **changes: Any):
        """A copy with some values changed (e.g. a bench with other truth values); a changed
        value that feeds the drive (sample time, encoder, torque limit) changes it there too."""
        new = dataclasses.replace(self, **changes)
        if "drive" not in changes:
            fed = {k: v for k, v in new.drive_inputs().items() if v != getattr(self.drive, k)}
            if fed:
                d = dataclasses.replace(self.drive, **fed, provenance={
                    **self.drive.provenance, **{k: v for k, v in new._drive_provenance().items() if k in fed}})
                new = dataclasses.replace(new, drive=d)
        return new


@dataclasses.dataclass(frozen=True)
class RseaParams(_ParamsBase):
    """RSEA of [JMD11], output-side quantities: I_M ddth = tau_M + k (th_H - th) - tau_res."""

    kind = "rsea_params"
    friction_a1_Nm: float
    friction_a2_Nm: float
    friction_a3_Nm_s_per_rad: float
    inertia_kg_m2: float
    spring_k_Nm_per_rad: float
    motor_torque_limit_Nm: float
    sample_time_s: float
    encoder_counts_per_rev: float
    stance_grf_fraction: float
    body_weight_N: float


@dataclasses.dataclass(frozen=True)
class CrseaParams(_ParamsBase):
    """Compact RSEA of [TMECH12]: motor, worm gear A(phi, mu), spring, spur gears N_S."""

    kind = "crsea_params"
    n_worm: float
    n_spur: float
    extended_inertia_kg_m2: float
    motor_inertia_kg_m2: float
    worm_wheel_inertia_kg_m2: float
    spring_k_Nm_per_rad: float
    worm_angle_rad: float
    worm_radius_ratio: float
    worm_friction_mu: float
    motor_torque_constant_Nm_per_A: float
    motor_continuous_torque_Nm: float
    motor_stall_torque_Nm: float
    motor_max_speed_rad_s: float
    output_torque_range_Nm: float
    pid_kp: float
    pid_kd: float
    pid_ki: float
    sample_time_s: float
    encoder_counts_per_rev: float


_MODELS: dict[str, type[_ParamsBase]] = {"rsea": RseaParams, "crsea": CrseaParams}

#: the value of a parameter set that is its drive's torque limit unless the drive states one
DRIVE_TORQUE_LIMIT = {"rsea_params": "motor_torque_limit_Nm", "crsea_params": "motor_stall_torque_Nm"}


def available_params() -> list[str]:
    """Names of the shipped parameter sets."""
    return sorted(p.stem for p in PARAMS_DIR.glob("*.yaml"))


def _resolve(name_or_path: str | Path) -> Path:
    """The file of a parameter set: a shipped set by its name among :func:`available_params` (a
    name stays a name, whatever the working directory holds), else a YAML file by its path, as
    Python opens it: relative to the working directory, the command line's (``--params FILE``);
    a study resolves its ``actuator.params`` against its own folder when it is validated."""
    text = str(name_or_path)
    names = available_params()
    if text in names:
        return PARAMS_DIR / f"{text}.yaml"
    p = Path(name_or_path)
    try:
        exists = bool(text.strip()) and p.exists()
    except (OSError, ValueError):       # a name too long for a path, or holding NUL
        exists = False
    if p.suffix in (".yaml", ".yml") or exists:
        if not exists:
            raise ConfigError(f"{p}: parameter-set file not found")
        if p.is_dir():
            raise ConfigError(f"{p}: is a folder; expected a parameter-set YAML file")
        return p
    shown = text if len(text) <= 80 else f"{text[:80]}... ({len(text)} characters)"
    raise ConfigError(f"unknown parameter set '{shown}'{did_you_mean(text[:200], names)}; "
                      f"available: {', '.join(names)}")


#: either kind of parameter set (a type hint for results that carry one)
ParamSet = Union[RseaParams, CrseaParams]


def load_params(name_or_path: "str | Path | RseaParams | CrseaParams") -> RseaParams | CrseaParams:
    """Load a parameter set by name (``bae2011_rsea``) or path to a YAML file.

    A parameter-set object is returned as it is (stages take the object; loading it
    again by a name is never needed). ``origin`` says where the set came from.
    """
    if isinstance(name_or_path, _ParamsBase):
        return name_or_path
    path = _resolve(name_or_path)
    shipped = path.resolve().parent == PARAMS_DIR.resolve()
    text = read_input_text(path, "a parameter set (YAML)", MAX_YAML_BYTES, ConfigError)
    try:
        raw = bounded_yaml(text, str(path), error=ConfigError)
    except yaml.YAMLError as err:
        raise ConfigError(f"{path}: not valid YAML ({yaml_problem(err)})") from None
    if not isinstance(raw, dict):
        raise ConfigError(f"{path}: expected a mapping with name, model, citation, values")
    for key in ("name", "model", "values"):
        if key not in raw:
            raise ConfigError(f"{path}: missing key '{key}'")
    model = raw["model"]
    if model not in _MODELS:
        raise ConfigError(f"{path}: model: found {model!r}, expected one of {', '.join(_MODELS)}")
    cls = _MODELS[model]
    fields = [f.name for f in dataclasses.fields(cls)
              if f.name not in ("name", "citation", "sources", "origin", "drive")]
    values = raw["values"]
    if not isinstance(values, dict):
        raise ConfigError(f"{path}: values: expected a mapping of parameter names")
    unknown = [k for k in values if k not in fields]
    if unknown:
        k = unknown[0]
        raise ConfigError(f"{path}: values.{k}: unknown parameter{did_you_mean(k, fields)}")
    missing = [f for f in fields if f not in values]
    if missing:
        raise ConfigError(f"{path}: values: missing {', '.join(missing)}")
    kwargs: dict[str, Any] = {}
    sources: dict[str, ParamSource] = {}
    for f in fields:
        entry = values[f]
        if not isinstance(entry, dict) or "value" not in entry or "unit" not in entry:
            raise ConfigError(f"{path}: values.{f}: expected a mapping with value and unit")
        if not (entry.get("source") or entry.get("assumed")):
            raise ConfigError(f"{path}: values.{f}: needs `source:` or `assumed:` (with the reasoning)")
        v = entry["value"]
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ConfigError(f"{path}: values.{f}.value: found {v!r}, expected a number")
        kwargs[f] = float(v)
        sources[f] = ParamSource(unit=str(entry["unit"]), source=str(entry.get("source", "") or ""),
                                 assumed=str(entry.get("assumed", "") or ""))
    origin = f"shipped set '{path.stem}'" if shipped else f"file '{path.name}'"
    unknown_top = [k for k in raw if k not in ("name", "model", "citation", "values", "drive")]
    if unknown_top:
        k = str(unknown_top[0])
        raise ConfigError(f"{path}: {k}: unknown key{did_you_mean(k, ['name', 'model', 'citation', 'values', 'drive'])}; "
                          "expected name, model, citation, values, drive")
    base = cls(name=str(raw["name"]), citation=str(raw.get("citation", "")), sources=sources,
               origin=origin, **kwargs)
    return dataclasses.replace(base, drive=parse_drive(
        raw.get("drive"), base.drive_inputs(), base._drive_provenance(), f"{path}: drive"))

#: the shipped parameter sets a function uses when its caller names none (one place for the
#: defaults): the compact RSEA of [TMECH12] and the RSEA of [JMD11]
DEFAULT_CRSEA = "kong2012_crsea"
DEFAULT_RSEA = "bae2011_rsea"
