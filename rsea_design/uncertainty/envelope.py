"""Pointwise multiplicative uncertainty of measured FRFs and its envelope.

For measured frequency responses G_i(jw) and a nominal model G_nom, the
pointwise multiplicative uncertainty is ``l_i(w) = |G_i(jw) / G_nom(jw) - 1|``
and the envelope is ``l(w) = max_i l_i(w)`` [TMECH12, Sec. IV: W(jw) Delta(jw)
= G_RO(jw) - 1 with G_nom = 1]. The nominal may be

- ``1`` (default) or any number: the PID loop G_RO is ideally 1 [TMECH12];
- a transfer function: ``control.TransferFunction`` or ``(num, den)`` in
  descending powers of s;
- a measured nominal :class:`~rsea_design.io.Frf`;
- ``"mean"``: the complex mean of the experiments at each frequency (the
  uncertainty is then the repeatability of the rig).

FRFs on different grids are interpolated onto the grid of the FRF with the
most points inside the common frequency range, **linearly in log frequency,
on log-magnitude and unwrapped phase** (not on re/im, which would shrink the
magnitude between points where the phase turns); a
:class:`FrequencyGridWarning` says so and the result's ``diagnostics`` records it.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import yaml

from ..diagnostics import warn as diag_warn
from ..errors import UncertaintyError
from ..io import Frf, as_frf, read_frf
from ..limits import MAX_JSON_BYTES, bounded_yaml, read_input_text
from ..results import Result


class UncertaintyWarning(UserWarning):
    """Base of the warnings of the uncertainty stage."""


class FrequencyGridWarning(UncertaintyWarning):
    """FRFs were on different frequency grids and were interpolated (or cut)."""


class SingleExperimentWarning(UncertaintyWarning):
    """One FRF only: the envelope shows no spread between experiments."""


class ZeroUncertaintyWarning(UncertaintyWarning):
    """The envelope is zero at some frequencies (floored for the fit)."""


@dataclasses.dataclass(frozen=True)
class UncertaintyEnvelope(Result):
    """Pointwise multiplicative uncertainties and their envelope.

    Attributes
    ----------
    w_rad_s : tuple of float
        The common frequency grid [rad/s], increasing.
    envelope : tuple of float
        ``max_i |G_i/G_nom - 1|`` at each frequency (magnitude, not dB).
    pointwise : tuple of tuple of float
        ``|G_i/G_nom - 1|`` of each experiment (one row per FRF).
    sources : tuple of str
        Where each FRF came from (file name or label).
    nominal : str
        Description of the nominal model.
    diagnostics : tuple of str
        Every warning raised while building the envelope.
    nominal_key : str
        The nominal as :func:`nominal_key` writes it (``"1"``, ``"mean"``, ``"tf:..."``; ``"frf:..."``
        for a measured nominal, which cannot be rebuilt): what the synthesis rebuilds the
        envelope with (:func:`nominal_from_key`).
    """

    kind = "uncertainty_envelope"

    w_rad_s: tuple[float, ...]
    envelope: tuple[float, ...]
    pointwise: tuple[tuple[float, ...], ...]
    sources: tuple[str, ...]
    nominal: str
    diagnostics: tuple[str, ...] = ()
    nominal_key: str = "1"


def _label(frf: Frf, i: int) -> str:
    base = frf.source or frf.metadata.get("label", "") or f"FRF #{i + 1}"
    extra = [f"{k} {frf.metadata[k]}" for k in ("amplitude_Nm", "period") if k in frf.metadata]
    return f"{base} ({', '.join(extra)})" if extra else base


def _check_frf(frf: Any, label: str) -> tuple[np.ndarray, np.ndarray]:
    if not isinstance(frf, Frf):
        raise UncertaintyError(f"{label}: expected an rsea_design.io.Frf, found {type(frf).__name__}")
    w = np.asarray(frf.w_rad_s, dtype=float).ravel()
    g = np.asarray(frf.response, dtype=complex).ravel()
    if w.size != g.size:
        raise UncertaintyError(f"{label}: {w.size} frequencies but {g.size} response values; "
                               "expected one response value per frequency")
    if w.size < 2:
        raise UncertaintyError(f"{label}: {w.size} frequency point(s), expected at least 2")
    bad = ~np.isfinite(w)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise UncertaintyError(f"{label}: frequency w[{k}] is {w[k]}; expected finite frequencies "
                               "[rad/s]")
    if (w <= 0).any():
        k = int(np.flatnonzero(w <= 0)[0])
        raise UncertaintyError(f"{label}: frequency w[{k}] = {w[k]:g} rad/s; expected positive "
                               "frequencies (drop the DC line)")
    if (np.diff(w) <= 0).any():
        k = int(np.flatnonzero(np.diff(w) <= 0)[0])
        raise UncertaintyError(f"{label}: frequencies not strictly increasing at w[{k}] = {w[k]:g}, "
                               f"w[{k + 1}] = {w[k + 1]:g} rad/s; expected sorted, distinct frequencies")
    badg = ~np.isfinite(g)
    if badg.any():
        k = int(np.flatnonzero(badg)[0])
        raise UncertaintyError(f"{label}: response at w = {w[k]:g} rad/s is {g[k]}; expected finite "
                               "complex values")
    if (g == 0).any():
        k = int(np.flatnonzero(g == 0)[0])
        if label.startswith("nominal"):
            raise UncertaintyError(f"{label}: response is 0 at w = {w[k]:g} rad/s; a nominal model "
                                   "must be nonzero at every measured frequency")
    return w, g


def interp_log_frequency(w: np.ndarray, g: np.ndarray, w_new: np.ndarray) -> np.ndarray:
    """Interpolate a complex response linearly in log w on log|g| and unwrapped phase.

    ``w_new`` must lie within ``[w[0], w[-1]]``.

    >>> w = np.array([1.0, 10.0])
    >>> g = np.array([1.0, 100.0 * np.exp(1j * np.pi / 2)])
    >>> np.round(interp_log_frequency(w, g, np.array([np.sqrt(10.0)])), 6)
    array([7.071068+7.071068j])
    """
    lw = np.log(w)
    mag = np.log(np.abs(g))
    ph = np.unwrap(np.angle(g))
    ln = np.log(w_new)
    return np.exp(np.interp(ln, lw, mag) + 1j * np.interp(ln, lw, ph))


def interp_envelope(w: np.ndarray, env: np.ndarray, w_new: np.ndarray) -> np.ndarray:
    """The envelope between the measured lines: **linear in log-magnitude against log-frequency**.

    The one rule of the toolkit for the uncertainty between two measured frequencies (the fit
    of W tightens against it, the synthesis checks W and |Q W| against it). Outside
    ``[w[0], w[-1]]`` the end values are held.

    >>> w = np.array([1.0, 100.0])
    >>> np.round(interp_envelope(w, np.array([0.01, 1.0]), np.array([0.5, 10.0, 1e3])), 6).tolist()
    [0.01, 0.1, 1.0]
    """
    lw = np.log(np.asarray(w, dtype=float))
    le = np.log(np.maximum(np.asarray(env, dtype=float), 1e-300))
    return np.exp(np.interp(np.log(np.asarray(w_new, dtype=float)), lw, le))


def nominal_key(nominal: Any) -> str:
    """The nominal model as a string that :func:`nominal_from_key` rebuilds it from.

    ``"mean"``; a number (``"1"``); ``"tf:{json num, den}"``; ``"frf:SOURCE"`` for a measured
    nominal (not rebuilt: its data are not in the string).

    >>> nominal_key(1), nominal_key("mean"), nominal_key(([1.0], [0.01, 1.0]))
    ('1', 'mean', 'tf:{"num": [1.0], "den": [0.01, 1.0]}')
    """
    if isinstance(nominal, str):
        return "mean"
    if isinstance(nominal, (int, float, np.floating, np.integer)):
        return format(float(nominal), ".17g")
    if isinstance(nominal, (complex, np.complexfloating)):
        return repr(complex(nominal))
    if isinstance(nominal, Frf):
        return f"frf:{nominal.source}"
    if hasattr(nominal, "num") and hasattr(nominal, "den") and not isinstance(nominal, (tuple, list)):
        num, den = nominal.num[0][0], nominal.den[0][0]      # control.TransferFunction
    else:
        num, den = nominal
    return "tf:" + json.dumps({"num": [float(v) for v in np.atleast_1d(num)],
                               "den": [float(v) for v in np.atleast_1d(den)]})


def nominal_from_key(key: str) -> Any:
    """The nominal that :func:`nominal_key` wrote (what :func:`uncertainty_envelope` takes);
    None for a measured nominal (``"frf:..."``), which the key cannot rebuild.

    >>> nominal_from_key("1"), nominal_from_key("mean"), nominal_from_key('tf:{"num": [1], "den": [1, 1]}')
    (1.0, 'mean', ([1.0], [1.0, 1.0]))
    """
    key = str(key).strip()
    if key == "mean":
        return "mean"
    if key.startswith("frf:"):
        return None
    if key.startswith("tf:"):
        try:
            d = json.loads(key[3:])
            return ([float(v) for v in d["num"]], [float(v) for v in d["den"]])
        except (ValueError, TypeError, KeyError) as err:
            raise UncertaintyError(f"nominal_key: {key!r} is not a transfer function "
                                   f"'tf:{{\"num\": [...], \"den\": [...]}}' ({err})") from None
    for kind in (float, complex):
        try:
            return kind(key)
        except ValueError:
            pass
    raise UncertaintyError(f"nominal_key: found {key!r}; expected a number, 'mean', 'tf:...' or "
                           "'frf:...'")


def _nominal_response(nominal: Any, w: np.ndarray, grids: list[tuple[np.ndarray, np.ndarray]]
                      ) -> tuple[np.ndarray, str]:
    """The nominal response on grid w and its description."""
    if isinstance(nominal, str):
        if nominal.strip().lower() != "mean":
            raise UncertaintyError(f"nominal: found {nominal!r}; expected 1, 'mean', a number, a "
                                   "transfer function (num, den) or an Frf")
        return np.mean(np.vstack([g for _, g in grids]), axis=0), "mean of the experiments"
    if isinstance(nominal, (int, float, complex, np.number)) and not isinstance(nominal, bool):
        if not np.isfinite(nominal) or nominal == 0:
            raise UncertaintyError(f"nominal: found {nominal!r}; expected a finite nonzero number")
        return np.full(w.shape, complex(nominal)), f"constant {nominal:g}"
    if isinstance(nominal, Frf):
        wn, gn = _check_frf(nominal, f"nominal FRF {nominal.source or ''}".strip())
        if w[0] < wn[0] * (1 - 1e-12) or w[-1] > wn[-1] * (1 + 1e-12):
            raise UncertaintyError(
                f"nominal FRF {nominal.source}: covers {wn[0]:g} to {wn[-1]:g} rad/s, expected it to "
                f"cover the experiments' common range {w[0]:g} to {w[-1]:g} rad/s")
        if wn.size == w.size and np.allclose(wn, w, rtol=1e-9, atol=0):
            return gn, f"measured FRF {nominal.source}"
        return (interp_log_frequency(wn, gn, np.clip(w, wn[0], wn[-1])),
                f"measured FRF {nominal.source} (interpolated in log frequency)")
    num = den = None
    # python-control here, not at the top: it imports matplotlib (about 2 s), and this module
    # is on the path of `rsea-design validate` (a W.json), which draws nothing
    import control

    if isinstance(nominal, control.TransferFunction):
        if nominal.ninputs != 1 or nominal.noutputs != 1:
            raise UncertaintyError(f"nominal: a {nominal.noutputs}x{nominal.ninputs} transfer "
                                   "function; expected SISO")
        if not nominal.isctime():
            raise UncertaintyError("nominal: a discrete-time transfer function; expected a "
                                   "continuous-time one (convert with d2c)")
        num = np.asarray(nominal.num[0][0], dtype=float)
        den = np.asarray(nominal.den[0][0], dtype=float)
    if num is None and isinstance(nominal, (tuple, list)) and len(nominal) == 2:
        try:
            num = np.atleast_1d(np.asarray(nominal[0], dtype=float))
            den = np.atleast_1d(np.asarray(nominal[1], dtype=float))
        except (TypeError, ValueError):
            num = den = None
    if num is None:
        raise UncertaintyError(f"nominal: found {type(nominal).__name__}; expected 1, 'mean', a "
                               "number, a control.TransferFunction, (num, den) or an Frf")
    if not (np.isfinite(num).all() and np.isfinite(den).all()) or not np.any(den):
        raise UncertaintyError(f"nominal: num {num.tolist()}, den {den.tolist()}; expected finite "
                               "coefficients and a nonzero denominator")
    s = 1j * w
    with np.errstate(divide="ignore", invalid="ignore"):
        gn = np.polyval(num, s) / np.polyval(den, s)
    if not np.isfinite(gn).all() or (gn == 0).any():
        raise UncertaintyError(f"nominal: ({num.tolist()}, {den.tolist()}) has a pole or zero on the "
                               "measured frequencies; expected finite nonzero values")
    return gn, f"transfer function num={num.tolist()} den={den.tolist()}"


def uncertainty_envelope(frfs: Sequence[Frf] | Frf, nominal: Any = 1, *,
                         warn: bool = True) -> UncertaintyEnvelope:
    """Pointwise multiplicative uncertainty ``|G_i/G_nom - 1|`` and its envelope.

    Parameters
    ----------
    frfs : Frf, control.FRD or a sequence of them
        Measured responses G_i(jw), frequencies in rad/s, positive and increasing.
    nominal : 1, number, "mean", control.TransferFunction, (num, den) or Frf
        The nominal model (default 1, as in [TMECH12]).
    warn : bool
        Emit the diagnostics as Python warnings too (default); False: only in the result's
        ``diagnostics`` (what the fit and the synthesis use: they report them themselves).

    Returns
    -------
    UncertaintyEnvelope

    Raises
    ------
    UncertaintyError
        No FRF, NaN/non-positive/unsorted frequencies (naming the FRF), non-finite
        responses, no common frequency range, a zero envelope everywhere.

    Warns
    -----
    FrequencyGridWarning
        Different grids: interpolated in log frequency onto the common range.
    SingleExperimentWarning
        A single FRF: no spread between experiments.

    Examples
    --------
    >>> w = np.array([1.0, 10.0, 100.0])
    >>> g1 = Frf(w, np.array([1.01, 1.1, 1.5 + 0j]), source="a")
    >>> g2 = Frf(w, np.array([0.99, 0.95, 0.6 + 0j]), source="b")
    >>> env = uncertainty_envelope([g1, g2])
    >>> np.round(env.envelope, 6).tolist()
    [0.01, 0.1, 0.5]
    """
    if isinstance(frfs, Frf) or hasattr(frfs, "frdata"):
        frfs = [frfs]
    frfs = [as_frf(f) if hasattr(f, "frdata") else f for f in frfs]   # control.FRD -> Frf
    if hasattr(nominal, "frdata"):
        nominal = as_frf(nominal, source="nominal")
    if not frfs:
        raise UncertaintyError("no FRF given; expected at least one measured frequency response")
    diagnostics: list[str] = []

    emit = warn

    def warn(msg: str, category: type[Warning]) -> None:
        diagnostics.append(msg)
        if emit:
            diag_warn(msg, category, stacklevel=3)

    labels = [_label(f, i) for i, f in enumerate(frfs)]
    grids = [_check_frf(f, lab) for f, lab in zip(frfs, labels)]
    if len(frfs) == 1:
        warn(f"{labels[0]}: a single FRF; the envelope shows no spread between experiments "
             "(measure several, e.g. at several amplitudes)", SingleExperimentWarning)
    same = all(g[0].size == grids[0][0].size and np.allclose(g[0], grids[0][0], rtol=1e-9, atol=0)
               for g in grids)
    if same:
        w = grids[0][0]
        resp = [g for _, g in grids]
    else:
        lo = max(g[0][0] for g in grids)
        hi = min(g[0][-1] for g in grids)
        if lo >= hi:
            spans = ", ".join(f"{lab}: {g[0][0]:g}-{g[0][-1]:g}" for lab, g in zip(labels, grids))
            raise UncertaintyError(f"the FRFs share no frequency range ({spans} rad/s); expected "
                                   "overlapping frequency grids")
        counts = [int(np.sum((g[0] >= lo) & (g[0] <= hi))) for g in grids]
        ref = int(np.argmax(counts))
        wr = grids[ref][0]
        w = wr[(wr >= lo) & (wr <= hi)]
        if w.size < 2:
            raise UncertaintyError(f"the FRFs' common range {lo:g} to {hi:g} rad/s holds {w.size} "
                                   "point(s) of the densest grid; expected at least 2")
        resp = [interp_log_frequency(wi, gi, w) for wi, gi in grids]
        warn(f"the FRFs are on different frequency grids; interpolated (linearly in log frequency, "
             f"on log-magnitude and unwrapped phase) onto the {w.size} points of {labels[ref]} within "
             f"their common range {lo:g} to {hi:g} rad/s", FrequencyGridWarning)
    if len(frfs) == 1 and isinstance(nominal, str) and nominal.strip().lower() == "mean":
        raise UncertaintyError(f"{labels[0]}: a single FRF against the mean of the FRFs (itself): the "
                               "uncertainty is zero; expected several FRFs (for a periodic log, one per "
                               "period: 'rsea-design uncertainty LOG --periods')")
    gn, desc = _nominal_response(nominal, w, [(w, r) for r in resp])
    pointwise = np.vstack([np.abs(r / gn - 1.0) for r in resp])
    env = pointwise.max(axis=0)
    if not (env > 1e-12).any():     # round-off of G/G_nom - 1 is ~1e-16
        raise UncertaintyError(f"the FRFs equal the nominal ({desc}) at every frequency: the "
                               "uncertainty is zero; expected measured responses that differ "
                               "(with 'mean', give more than one FRF)")
    return UncertaintyEnvelope(w_rad_s=tuple(float(x) for x in w),
                               envelope=tuple(float(x) for x in env),
                               pointwise=tuple(tuple(float(x) for x in row) for row in pointwise),
                               sources=tuple(labels), nominal=desc,
                               diagnostics=tuple(diagnostics), nominal_key=nominal_key(nominal))


def read_nominal(spec: str):
    """A nominal model from a command-line value: ``"1"`` (or any number), ``"mean"``, or a file.

    Files: a transfer-function file (``.json``, ``.yaml``, ``.yml``) holding
    ``{num: [...], den: [...]}`` in descending powers of s, or an FRF file (anything
    else: CSV or .mat with ``w`` and ``re``/``im`` or ``mag_db``/``phase_deg``).

    Returns
    -------
    float, "mean", (num, den) or Frf
        What :func:`uncertainty_envelope` takes as ``nominal``.

    >>> read_nominal("1"), read_nominal("mean")
    (1.0, 'mean')
    """
    text = str(spec).strip()
    if text.lower() == "mean":
        return "mean"
    try:
        return float(text)
    except ValueError:
        pass
    path = Path(text)
    if not path.exists():
        raise UncertaintyError(f"--nominal: {text!r} is neither 1, 'mean', a number nor an existing "
                               "file (FRF file, or .json/.yaml with num and den)")
    if path.suffix.lower() in (".json", ".yaml", ".yml"):
        text = read_input_text(path, "a transfer-function file {num, den}", MAX_JSON_BYTES)
        try:  # JSON is YAML; aliases, depth and recursion bounded
            data = bounded_yaml(text, str(path), error=UncertaintyError)
        except yaml.YAMLError as err:
            raise UncertaintyError(f"{path}: not valid JSON/YAML ({err}); expected "
                                   "{num: [...], den: [...]}") from None
        if not isinstance(data, dict) or "num" not in data or "den" not in data:
            found = sorted(data) if isinstance(data, dict) else type(data).__name__
            raise UncertaintyError(f"{path}: expected keys 'num' and 'den' (descending powers of s), "
                                   f"found {found}")
        unknown = sorted(set(data) - {"num", "den", "description"})
        if unknown:
            raise UncertaintyError(f"{path}: unknown key(s) {unknown}; expected num, den and an "
                                   "optional description")
        out = []
        for key in ("num", "den"):
            val = data[key]
            val = [val] if isinstance(val, (int, float)) else val
            try:
                arr = [float(v) for v in val]
            except (TypeError, ValueError):
                raise UncertaintyError(f"{path}: '{key}' is {val!r}; expected a list of numbers") from None
            if not arr or not all(np.isfinite(arr)):
                raise UncertaintyError(f"{path}: '{key}' is {val!r}; expected a nonempty list of "
                                       "finite numbers")
            out.append(arr)
        if not any(out[1]):
            raise UncertaintyError(f"{path}: 'den' is all zeros")
        return tuple(out)
    return read_frf(path)
