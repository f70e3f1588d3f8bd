"""Standard motion-sickness doses: ISO 2631-1 W_f weighting, MSDV, the ISO MSI estimate, and the
O'Hanlon & McCauley motion sickness incidence for vertical sinusoids.

Units: accelerations in m/s², frequencies in Hz at the interface (ω = 2πf in rad/s inside where a
formula needs it), MSDV in m/s^1.5, MSI in percent.

W_f (ISO 2631-1:1997, 6.4 and Table 3; band limits f1 = 0.08 Hz, f2 = 0.63 Hz, a–v transition
f3 = ∞, f4 = 0.25 Hz, Q4 = 0.86; upward step f5 = 0.0625 Hz, Q5 = 0.80, f6 = 0.10 Hz, Q6 = 0.80;
Q1 = Q2 = 1/√2; gain 1), with s = j·2πf and ω_i = 2π f_i:

- high-pass     H_h = 1 / (1 + ω1/(Q1 s) + (ω1/s)²)
- low-pass      H_l = 1 / (1 + s/(Q2 ω2) + (s/ω2)²)
- transition    H_t = (1 + s/ω3) / (1 + s/(Q4 ω4) + (s/ω4)²)   (f3 = ∞: numerator 1)
- upward step   H_s = (s² + s ω5/Q5 + ω5²) / (s² + s ω6/Q6 + ω6²)
- W_f = H_h · H_l · H_t · H_s

>>> round(float(wf_magnitude(0.1585)), 3)
1.004
"""

from __future__ import annotations

import functools
import math
import warnings
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from msdata.errors import Finding, ParameterError, describe
from msdata.findings import Code

__all__ = [
    "G_M_S2",
    "NonStandardAxisWarning",
    "UnverifiedFormulaWarning",
    "msdv",
    "msi_iso",
    "msi_ohanlon",
    "weight_wf",
    "wf_magnitude",
    "wf_sos",
]

FloatArray = NDArray[np.float64]

G_M_S2 = 9.81
"""Standard gravity used by the O'Hanlon / McCauley formulas to express accelerations in g, m/s²."""

_F1, _F2, _F4, _F5, _F6 = 0.08, 0.63, 0.25, 0.0625, 0.10
_Q1 = _Q2 = 1.0 / math.sqrt(2.0)
_Q4, _Q5, _Q6 = 0.86, 0.80, 0.80
_MIN_FS_HZ = 5.0


class NonStandardAxisWarning(UserWarning):
    """An ISO 2631-1 quantity defined for the vertical axis was applied to another axis."""


class UnverifiedFormulaWarning(UserWarning):
    """A formula whose coefficients could not be checked against the original publication was used."""


def _w(f_hz: float) -> float:
    return 2.0 * math.pi * f_hz


def _analog_stages() -> list[tuple[list[float], list[float]]]:
    """(b, a) polynomials in s (highest power first) of the four W_f stages."""
    w1, w2, w4, w5, w6 = _w(_F1), _w(_F2), _w(_F4), _w(_F5), _w(_F6)
    return [
        ([1.0, 0.0, 0.0], [1.0, w1 / _Q1, w1 * w1]),  # high-pass
        ([0.0, 0.0, w2 * w2], [1.0, w2 / _Q2, w2 * w2]),  # low-pass
        ([0.0, 0.0, w4 * w4], [1.0, w4 / _Q4, w4 * w4]),  # a–v transition, f3 = ∞
        ([1.0, w5 / _Q5, w5 * w5], [1.0, w6 / _Q6, w6 * w6]),  # upward step
    ]


def wf_magnitude(freq_hz: ArrayLike) -> FloatArray:
    """|W_f(j·2πf)| of the analog ISO 2631-1 motion-sickness weighting.

    Parameters
    ----------
    freq_hz
        Frequencies, Hz (> 0).

    Returns
    -------
    numpy.ndarray
        Magnitude, dimensionless, same shape as ``freq_hz``.

    >>> wf_magnitude([0.1, 1.0]).round(4).tolist()
    [0.6951, 0.0235]
    """
    f = np.asarray(freq_hz, dtype=np.float64)
    if np.any(~np.isfinite(f)) or np.any(f <= 0):
        raise ParameterError(
            describe("invalid frequency", field="freq_hz", expected="finite frequencies > 0 Hz", found=str(f))
        )
    s = 2j * np.pi * f
    h = np.ones_like(s)
    for b, a in _analog_stages():
        h = h * np.polyval(b, s) / np.polyval(a, s)
    return np.abs(h)


def _check_fs(fs_hz: float) -> float:
    fs = float(fs_hz)
    if not (math.isfinite(fs) and fs >= _MIN_FS_HZ):
        raise ParameterError(
            describe(
                "sampling rate too low or invalid for the W_f weighting",
                field="fs_hz",
                expected=f"a rate >= {_MIN_FS_HZ:g} Hz (the bilinear transform warps the 0.63 Hz band "
                "edge by < 2 % there)",
                found=repr(fs_hz),
            )
        )
    return fs


def wf_sos(fs_hz: float) -> FloatArray:
    """Digital W_f as second-order sections for :func:`scipy.signal.sosfilt`.

    Each of the four analog stages is discretised on its own by the bilinear transform (no
    pre-warping; at 100 Hz the frequency warping at 1 Hz is 3e-4). Second-order sections stay
    well-conditioned where a single 8th-order transfer function with poles near z = 1 would not.

    Parameters
    ----------
    fs_hz
        Sampling rate, Hz (>= 5).

    Returns
    -------
    numpy.ndarray
        (4, 6) array ``[b0, b1, b2, 1, a1, a2]`` per section (scipy ``sos`` layout), overall gain 1.
    """
    return _wf_sos_cached(_check_fs(fs_hz)).copy()


@functools.lru_cache(maxsize=32)
def _wf_sos_cached(fs: float) -> FloatArray:
    """The design of :func:`wf_sos`, once per sampling rate (it costs ~10 ms)."""
    from scipy.signal import bilinear

    rows = []
    for b, a in _analog_stages():
        bz, az = bilinear(b, a, fs=fs)
        bz = np.concatenate([np.zeros(3 - len(bz)), bz])
        az = np.concatenate([np.zeros(3 - len(az)), az])
        rows.append(np.concatenate([bz / az[0], az / az[0]]))
    return np.array(rows)


def weight_wf(
    acc: ArrayLike,
    fs_hz: float,
    axis: int = 0,
    initial: Literal["steady", "zero"] = "steady",
) -> FloatArray:
    """Apply the ISO 2631-1 W_f weighting to accelerations sampled at ``fs_hz``.

    Parameters
    ----------
    acc
        Accelerations, m/s², uniformly sampled along ``axis`` (e.g. (n,) or (n, 3)).
    fs_hz
        Sampling rate, Hz (>= 5).
    axis
        Time axis of ``acc``.
    initial
        ``"steady"`` (default): the filter starts in the steady state of the first sample, as if the
        signal had been constant before the record. W_f has no DC gain, so a constant offset (gravity in a
        specific-force z channel) then contributes nothing. ``"zero"``: zero initial state (a constant
        offset then produces a start transient).

    Returns
    -------
    numpy.ndarray
        Weighted acceleration a_w, m/s², same shape as ``acc``.
    """
    from scipy.signal import sosfilt, sosfilt_zi

    x = np.asarray(acc, dtype=np.float64)
    if x.ndim == 0 or x.shape[axis] < 2 or not np.all(np.isfinite(x)):
        raise ParameterError(
            describe(
                "accelerations unusable for weighting",
                field="acc",
                expected="at least 2 finite samples along the time axis, m/s²",
                found=f"shape {x.shape}, {int(np.sum(~np.isfinite(x)))} non-finite values",
            )
        )
    sos = wf_sos(fs_hz)
    if initial == "zero":
        return np.asarray(sosfilt(sos, x, axis=axis))
    if initial != "steady":
        raise ParameterError(
            describe(
                "unknown initial state", field="initial", expected="'steady' or 'zero'", found=repr(initial)
            )
        )
    xm = np.moveaxis(x, axis, -1)
    zi = sosfilt_zi(sos)  # (4, 2) for a unit step
    zi_full = zi[:, None, :] * xm[..., 0].reshape(1, -1, 1)  # (4, m, 2)
    flat = xm.reshape(-1, xm.shape[-1])
    y, _ = sosfilt(sos, flat, axis=-1, zi=zi_full)
    return np.moveaxis(np.asarray(y).reshape(xm.shape), -1, axis)


def msdv(
    acc: ArrayLike,
    fs_hz: float,
    weighted: bool = True,
    axis: int = 0,
) -> float | FloatArray:
    """Motion sickness dose value MSDV = (∫ a_w² dt)^½ (ISO 2631-1:1997, 9.2.2), m/s^1.5.

    Parameters
    ----------
    acc
        Accelerations, m/s², along ``axis`` (e.g. the vertical specific force, gravity included).
    fs_hz
        Sampling rate, Hz.
    weighted
        True (default): W_f-weighted (:func:`weight_wf`, steady initial state, so gravity drops out).
        False: the unweighted dose of the acceleration minus its mean (the mean is removed because a
        specific-force channel carries gravity).
    axis
        Time axis of ``acc``.

    Returns
    -------
    float or numpy.ndarray
        MSDV per channel, m/s^1.5 (float for a 1-D input). The integral is the rectangle sum
        Σ a_w² / fs.

    >>> t = np.arange(0, 7200, 0.01)
    >>> round(float(msdv(np.sin(2 * np.pi * 0.2 * t), 100.0)), 1)
    59.5
    """
    fs = _check_fs(fs_hz)
    x = np.asarray(acc, dtype=np.float64)
    if weighted:
        a = weight_wf(x, fs, axis=axis)
    else:
        if x.ndim == 0 or x.shape[axis] < 2 or not np.all(np.isfinite(x)):
            raise ParameterError(
                describe(
                    "accelerations unusable for a dose",
                    field="acc",
                    expected="at least 2 finite samples along the time axis, m/s²",
                    found=f"shape {x.shape}",
                )
            )
        a = x - x.mean(axis=axis, keepdims=True)
    out = np.sqrt(np.sum(a * a, axis=axis) / fs)
    return float(out) if np.ndim(out) == 0 else np.asarray(out)


def msi_iso(
    msdv_m_s1_5: ArrayLike,
    k_m: float = 1.0 / 3.0,
    axis: str = "z",
    findings: list[Finding] | None = None,
) -> float | FloatArray:
    """ISO 2631-1:1997 Annex D estimate of the percentage who may vomit: MSI = K_m · MSDV_z, %.

    The relation is defined for vertical (z) motion of 0.1–0.5 Hz, K_m ≈ 1/3 for a mixed population of
    unadapted adults. Applied to a horizontal axis (``axis="x"`` or ``"y"``) it is non-standard: a
    :class:`NonStandardAxisWarning` is issued, or, if ``findings`` is a list, a ``Finding`` with code
    ``"nonstandard_axis"`` is appended to it instead. The value is not capped at 100 %.

    Parameters
    ----------
    msdv_m_s1_5
        Motion sickness dose value(s), m/s^1.5.
    k_m
        Constant K_m, %/(m/s^1.5) (> 0).
    axis
        Axis the dose was computed on: ``"z"`` (standard), ``"x"`` or ``"y"``.
    findings
        Optional list collecting a data-quality ``Finding`` instead of a warning.

    Returns
    -------
    float or numpy.ndarray
        MSI, %.

    >>> round(msi_iso(59.5), 2)
    19.83
    """
    if not (math.isfinite(k_m) and k_m > 0):
        raise ParameterError(
            describe("invalid K_m", field="k_m", expected="a finite number > 0", found=repr(k_m))
        )
    if axis not in ("x", "y", "z"):
        raise ParameterError(
            describe("unknown axis", field="axis", expected="'x', 'y' or 'z'", found=repr(axis))
        )
    d = np.asarray(msdv_m_s1_5, dtype=np.float64)
    if np.any(~np.isfinite(d)) or np.any(d < 0):
        raise ParameterError(
            describe("invalid MSDV", field="msdv_m_s1_5", expected="finite values >= 0 m/s^1.5", found=str(d))
        )
    if axis != "z":
        msg = (
            f"ISO 2631-1 Annex D relates MSI to the vertical dose MSDV_z only; applying K_m to the "
            f"{axis} axis is non-standard (no validated K_m for horizontal motion)"
        )
        if findings is not None:
            findings.append(Code.NONSTANDARD_AXIS.finding(msg))
        else:
            warnings.warn(msg, NonStandardAxisWarning, stacklevel=2)
    out = k_m * d
    return float(out) if out.ndim == 0 else out


def _norm_cdf(z: FloatArray) -> FloatArray:
    from scipy.special import ndtr

    return np.asarray(ndtr(z))


def msi_ohanlon(
    freq_hz: ArrayLike,
    acc_rms_m_s2: ArrayLike,
    duration_s: float = 7200.0,
    model: Literal["ohanlon1974", "mccauley1976"] = "ohanlon1974",
) -> float | FloatArray:
    """Motion sickness incidence (% who vomit) for vertical sinusoidal motion, after O'Hanlon & McCauley.

    ``model="ohanlon1974"`` (default; 2-hour exposures only): the fit of O'Hanlon & McCauley (1974,
    Aerospace Medicine 45(4):366–369) in the form given by Lloyd (1989, *Seakeeping: Ship Behaviour in
    Rough Weather*) and Lewis (ed., 1989, *Principles of Naval Architecture* III)::

        MSI = 100 · Φ( (log10(ā / g) − μ) / 0.4 ),   μ = −0.819 + 2.32 · (log10 ω)²

    with ω = 2π·f in **rad/s** (μ is smallest, i.e. sickness largest, at ω = 1 rad/s ≈ 0.16 Hz),
    ā the mean absolute vertical acceleration, g = 9.81 m/s² and Φ the standard normal CDF. For a
    sinusoid ā = (2√2/π)·a_rms, which is how ``acc_rms_m_s2`` is converted. Checked against the
    implementation of the same formula in the Marine Systems Simulator toolbox (Fossen & Perez,
    ``HMmsi.m``, J. M. de la Cruz 2000), which also takes ω in rad/s and ā as mean |a|.

    ``model="mccauley1976"``: the time-dependent refinement of McCauley, Royal, Wylie, O'Hanlon & Mackie
    (1976, Human Factors Research TR 1733-2)::

        MSI = 100 · Φ(z_a) · Φ(z_t)
        z_a = 2.128·log10(a) − 9.277·log10(f) − 5.809·(log10 f)² − 1.851
        z_t = 1.134·z_a + 1.989·log10(t) − 2.904

    with a the RMS acceleration in g, f in Hz and t the exposure in minutes. **These coefficients are
    quoted from secondary literature and could not be verified against the 1976 report** (its only
    available scan is not machine-readable); a :class:`UnverifiedFormulaWarning` is issued.

    Parameters
    ----------
    freq_hz
        Frequency of the vertical sinusoid, Hz (> 0). The fits cover about 0.08–0.7 Hz.
    acc_rms_m_s2
        RMS vertical acceleration, m/s² (> 0). The fits cover about 0.03–0.55 g.
    duration_s
        Exposure, s. ``ohanlon1974`` is a 2-hour fit and requires 7200 s.
    model
        ``"ohanlon1974"`` or ``"mccauley1976"``.

    Returns
    -------
    float or numpy.ndarray
        MSI, %.

    >>> round(msi_ohanlon(1 / (2 * np.pi), 9.81 * 10**-0.819 * np.pi / (2 * np.sqrt(2))), 6)
    50.0
    """
    f = np.asarray(freq_hz, dtype=np.float64)
    a = np.asarray(acc_rms_m_s2, dtype=np.float64)
    _check_msi_inputs(f, a, duration_s, model)
    if model == "ohanlon1974":
        out = _msi_ohanlon1974(f, a, duration_s)
    else:
        out = _msi_mccauley1976(f, a, duration_s)
    return float(out) if np.ndim(out) == 0 else np.asarray(out)


def _check_msi_inputs(f: FloatArray, a: FloatArray, duration_s: float, model: str) -> None:
    """Raise :class:`ParameterError` for an input :func:`msi_ohanlon` does not take: frequency,
    acceleration, duration, then the model name."""
    if np.any(~np.isfinite(f)) or np.any(f <= 0):
        raise ParameterError(
            describe("invalid frequency", field="freq_hz", expected="finite > 0 Hz", found=str(f))
        )
    if np.any(~np.isfinite(a)) or np.any(a <= 0):
        raise ParameterError(
            describe(
                "invalid acceleration", field="acc_rms_m_s2", expected="finite > 0 m/s² (RMS)", found=str(a)
            )
        )
    if not (math.isfinite(duration_s) and duration_s > 0):
        raise ParameterError(
            describe("invalid duration", field="duration_s", expected="finite > 0 s", found=repr(duration_s))
        )
    if model not in ("ohanlon1974", "mccauley1976"):
        raise ParameterError(
            describe(
                "unknown model", field="model", expected="'ohanlon1974' or 'mccauley1976'", found=repr(model)
            )
        )


def _msi_ohanlon1974(f: FloatArray, a: FloatArray, duration_s: float) -> FloatArray:
    """MSI, %, of O'Hanlon & McCauley (1974) for 2-hour exposures (see :func:`msi_ohanlon`)."""
    if duration_s != 7200.0:
        raise ParameterError(
            describe(
                "the O'Hanlon & McCauley (1974) fit is for 2-hour exposures only",
                field="duration_s",
                expected="7200 s",
                found=f"{duration_s!r} s",
                fix="use model='mccauley1976' for other exposure times",
            )
        )
    omega = 2.0 * np.pi * f
    mu = -0.819 + 2.32 * np.log10(omega) ** 2
    a_mean = (2.0 * np.sqrt(2.0) / np.pi) * a
    return 100.0 * _norm_cdf((np.log10(a_mean / G_M_S2) - mu) / 0.4)


def _msi_mccauley1976(f: FloatArray, a: FloatArray, duration_s: float) -> FloatArray:
    """MSI, %, of McCauley et al. (1976) after ``duration_s`` (unverified coefficients: warns, as
    raised from the caller of :func:`msi_ohanlon`)."""
    warnings.warn(
        "msi_ohanlon(model='mccauley1976'): coefficients quoted from secondary literature, not "
        "verified against McCauley et al. (1976)",
        UnverifiedFormulaWarning,
        stacklevel=3,
    )
    lf = np.log10(f)
    za = 2.128 * np.log10(a / G_M_S2) - 9.277 * lf - 5.809 * lf**2 - 1.851
    zt = 1.134 * za + 1.989 * math.log10(duration_s / 60.0) - 2.904
    return 100.0 * _norm_cdf(za) * _norm_cdf(zt)
