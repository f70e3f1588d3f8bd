"""Resampling onto a uniform grid (:func:`resample`): the anti-alias filter when downsampling, linear
interpolation for vectors, SLERP for orientation, and the gaps bridged or masked."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from msdata import _quat
from msdata._arrays import finite_rows
from msdata.align._grid import FloatArray, _lowpass
from msdata.errors import Finding, ParameterError, describe
from msdata.findings import Code
from msdata.stream import Stream


def _gap_mask(
    grid: FloatArray, t: FloatArray, max_gap_s: float
) -> tuple[NDArray[np.bool_], set[tuple[float, float]], set[tuple[float, float]]]:
    """Valid grid points for samples ``t``: inside the span and not inside a gap longer than max_gap_s.

    Returns the mask and the gaps, as (first, last sample time) s: those bridged (longer than 1.5
    median intervals, up to ``max_gap_s``) and those masked (longer, holding at least one grid point: a
    gap between two target samples masks nothing and is not one). Sets, so that a gap every channel of a
    stream shares (acc, gyr, orientation of one packet) counts once.
    """
    valid = (grid >= t[0]) & (grid <= t[-1])
    if t.size < 2:
        return valid & (grid == t[0]), set(), set()
    dt = np.diff(t)
    nominal = float(np.median(dt))
    long_gap = dt > max(max_gap_s, 1.5 * nominal) + 1e-9
    short_gap = (dt > 1.5 * nominal + 1e-9) & ~long_gap
    masking = np.zeros(0, dtype=np.intp)
    if long_gap.any():
        k = np.searchsorted(t, grid, side="right") - 1  # interval index of each grid point
        k = np.clip(k, 0, dt.size - 1)
        inside = long_gap[k] & (grid > t[k]) & (grid < t[np.minimum(k + 1, t.size - 1)])
        valid &= ~inside
        masking = np.unique(k[inside])
    short = {(float(t[i]), float(t[i + 1])) for i in np.flatnonzero(short_gap)}
    return valid, short, {(float(t[i]), float(t[i + 1])) for i in masking}


def _uniform_native(t: FloatArray, a: FloatArray, rate: float) -> tuple[FloatArray, FloatArray]:
    tu = np.arange(t[0], t[-1] + 0.5 / rate, 1.0 / rate)
    tu = tu[tu <= t[-1] + 1e-12]
    cols = [np.interp(tu, t, a[:, j]) for j in range(a.shape[1])]
    return tu, np.column_stack(cols)


def _hemisphere(q: FloatArray) -> FloatArray:
    """Quaternions made sign-continuous (q and −q are one rotation), for filtering the components."""
    if q.shape[0] < 2:
        return q
    d = np.einsum("ij,ij->i", q[1:], q[:-1])
    flips = np.concatenate([[1.0], np.where(d < 0, -1.0, 1.0)])
    return q * np.cumprod(flips)[:, None]


def resample(
    stream: Stream,
    grid: ArrayLike,
    *,
    max_gap_s: float = 0.1,
    antialias: bool = True,
    label: str | None = None,
    orientation_where: ArrayLike | None = None,
) -> Stream:
    """Resample ``stream`` onto the uniform ``grid`` (s on the stream's own time axis).

    - Vectors (acc, gyr, extras): linear interpolation; orientation: SLERP (SciPy ``Slerp``).
    - Downsampling (native rate > 1.05 × grid rate): each contiguous segment is first interpolated
      onto a uniform grid at its native rate, then low-passed with a zero-phase 4th-order Butterworth
      filter at 0.4 × the grid rate (``scipy.signal.sosfiltfilt``). Orientation is filtered the same
      way on sign-continuous quaternion components (renormalised; valid for the small rotations
      between samples), then SLERPed.
    - Gaps (between valid samples) up to ``max_gap_s`` are interpolated (lost packets); grid points
      inside longer gaps and outside the stream's span are NaN.

    ``orientation_where`` (boolean, one per grid point) limits the orientation to those points (NaN
    elsewhere), to save the SLERP work where no orientation is needed. Grid points that coincide with
    samples (within 1 ns) take the sample itself.

    Findings: ``gap_interpolated`` (info), ``gap_masked`` (warning), ``partial_coverage`` (info).
    The returned stream has ``t = grid``, ``nominal_rate_hz`` = grid rate and a log line per step.
    """
    g = np.asarray(grid, dtype=np.float64)
    if g.size < 2:
        raise ParameterError(
            describe("resampling grid too short", field="grid", expected="≥ 2 points", found=str(g.size))
        )
    where_o = _orientation_where(orientation_where, g)
    t = np.asarray(stream.t)
    rate = 1.0 / float(np.median(np.diff(g)))
    native = stream.measured_rate_hz if t.size > 1 else rate
    plan = _Plan(g, t, native, rate, antialias and native > 1.05 * rate, 0.4 * rate, max_gap_s)
    tally = _GapTally()
    acc = _resample_vectors(plan, stream.acc, tally)
    gyr = _resample_vectors(plan, stream.gyr, tally)
    extras = {k: _resample_vectors(plan, v, None) for k, v in stream.extras.items()}
    quat = _resample_quat(plan, stream.quat, where_o, tally)
    findings = _resample_findings(plan, tally, label or stream.name)
    return stream.replace(
        t=g,
        acc=acc,
        gyr=gyr,
        quat=quat,
        nominal_rate_hz=rate,
        extras={k: v for k, v in extras.items() if v is not None},
        log=(*stream.log, _resample_log(plan)),
        findings=(*stream.findings, *findings),
    )


@dataclass(frozen=True)
class _Plan:
    """What :func:`resample` does: the grid, the samples' times, the rates and the anti-alias filter."""

    g: FloatArray
    t: FloatArray
    native: float
    rate: float
    down: bool
    cutoff: float
    max_gap_s: float


@dataclass
class _GapTally:
    """Gaps met while resampling acc, gyr and orientation (extras are not counted), each gap once:
    (first, last sample time) s of the bridged and the masked ones."""

    bridged: set[tuple[float, float]] = field(default_factory=set)
    masked: set[tuple[float, float]] = field(default_factory=set)

    def add(self, short: set[tuple[float, float]], long: set[tuple[float, float]]) -> None:
        self.bridged |= short
        self.masked |= long

    @property
    def short(self) -> int:
        return len(self.bridged)

    @property
    def long(self) -> int:
        return len(self.masked)

    @property
    def longest_short(self) -> float:
        return max((b - a for a, b in self.bridged), default=0.0)

    @property
    def masked_s(self) -> float:
        return float(sum(b - a for a, b in sorted(self.masked)))


def _orientation_where(orientation_where: ArrayLike | None, g: FloatArray) -> NDArray[np.bool_] | None:
    if orientation_where is None:
        return None
    where_o = np.asarray(orientation_where, bool)
    if where_o.shape != g.shape:
        raise ParameterError(
            describe(
                "orientation_where does not match the grid",
                field="orientation_where",
                expected=f"{g.size} booleans",
                found=str(where_o.shape),
            )
        )
    return where_o


def _resample_vectors(plan: _Plan, a_in: FloatArray | None, tally: _GapTally | None) -> FloatArray | None:
    """A (n,) or (n, k) channel on the grid (linear; anti-aliased when downsampling). An axis NaN
    throughout is not recorded: it stays NaN and does not invalidate the others."""
    if a_in is None:
        return None
    a = np.asarray(a_in)
    g = plan.g
    a2 = a if a.ndim == 2 else a[:, None]
    full = np.full((g.size, a2.shape[1]), np.nan)
    rec = ~np.all(np.isnan(a2), axis=0)
    a2 = a2[:, rec]
    ok = finite_rows(a2)
    out = np.full((g.size, a2.shape[1]), np.nan)
    if ok.sum() < 2:
        return full if a.ndim == 2 else full[:, 0]
    tt, aa = plan.t[ok], a2[ok]
    valid, short, long = _gap_mask(g, tt, plan.max_gap_s)
    if tally is not None:
        tally.add(short, long)
    if plan.down:
        for s0, s1 in _segments(tt, plan.max_gap_s):
            if s1 - s0 < 2:
                continue
            tu, au = _uniform_native(tt[s0:s1], aa[s0:s1], plan.native)
            au = _lowpass(au, plan.native, plan.cutoff)
            sel = valid & (g >= tu[0]) & (g <= tu[-1])
            for j in range(a2.shape[1]):
                out[sel, j] = np.interp(g[sel], tu, au[:, j])
        valid &= finite_rows(out)
    else:
        for j in range(a2.shape[1]):
            out[valid, j] = np.interp(g[valid], tt, aa[:, j])
    out[~valid] = np.nan
    full[:, rec] = out
    return full if a.ndim == 2 else full[:, 0]


def _resample_quat(
    plan: _Plan, q_in: FloatArray | None, where_o: NDArray[np.bool_] | None, tally: _GapTally
) -> FloatArray | None:
    """The orientation on the grid: SLERP per contiguous segment (filtered first when downsampling)."""
    if q_in is None:
        return None
    g = plan.g
    q = np.asarray(q_in)
    ok = finite_rows(q)
    quat = np.full((g.size, 4), np.nan)
    if ok.sum() < 2:
        return quat
    tt, qq = plan.t[ok], _hemisphere(q[ok])
    valid, short, long = _gap_mask(g, tt, plan.max_gap_s)
    tally.add(short, long)
    for s0, s1 in _segments(tt, plan.max_gap_s):
        if s1 - s0 < 2:
            continue
        ts_, qs_ = tt[s0:s1], qq[s0:s1]
        if plan.down:
            ts_, qs_ = _uniform_native(ts_, qs_, plan.native)
            qs_ = _lowpass(qs_, plan.native, plan.cutoff)
        sel = valid & (g >= ts_[0]) & (g <= ts_[-1])
        if where_o is not None:
            sel &= where_o
        if sel.any():
            quat[sel] = _slerp_at(ts_, qs_, g[sel])
    quat[~valid] = np.nan
    if where_o is not None:
        quat[~where_o] = np.nan
    return quat


def _resample_log(plan: _Plan) -> str:
    if plan.down:
        return (
            f"resample: {plan.native:.4g} Hz → {plan.rate:.4g} Hz; anti-alias zero-phase Butterworth order 4 "
            f"at {plan.cutoff:.4g} Hz; linear interpolation (vectors), SLERP (orientation)"
        )
    return (
        f"resample: {plan.native:.4g} Hz → {plan.rate:.4g} Hz without filter (not downsampling); linear "
        "interpolation (vectors), SLERP (orientation)"
    )


def _resample_findings(plan: _Plan, tally: _GapTally, name: str) -> list[Finding]:
    findings = []
    gap = plan.max_gap_s
    if tally.short:
        n = tally.short
        msg = (
            f"{n} gap{'s' if n != 1 else ''} up to {gap:g} s (longest {tally.longest_short:.3g} s) "
            f"{'were' if n != 1 else 'was'} interpolated"
        )
        findings.append(Code.GAP_INTERPOLATED.finding(msg, tally.short, name))
    if tally.long:
        msg = (
            f"{tally.long} gap{'s' if tally.long != 1 else ''} longer than {gap:g} s ({tally.masked_s:.3g} s "
            f"in total) {'are' if tally.long != 1 else 'is'} masked (NaN) and excluded from the metrics"
        )
        findings.append(Code.GAP_MASKED.finding(msg, tally.long, name))
    g, t = plan.g, plan.t
    span = (g >= t[0]) & (g <= t[-1])
    if span.mean() < 0.999:
        msg = (
            f"the stream covers {100 * span.mean():.1f} % of the common time grid "
            f"({t[0]:.2f}–{t[-1]:.2f} s of {g[0]:.2f}–{g[-1]:.2f} s); the rest is NaN"
        )
        findings.append(Code.PARTIAL_COVERAGE.finding(msg, int((~span).sum()), name))
    return findings


def _slerp_at(ts: FloatArray, qs: FloatArray, gs: FloatArray) -> FloatArray:
    """SLERP of the orientations ``qs`` at times ``ts`` to the sorted times ``gs``: SciPy ``Slerp``'s
    arithmetic (:func:`_slerp`).

    Only the samples bracketing ``gs`` enter the SLERP (same result, less work when ``gs`` is sparse);
    times that coincide with a sample (within 1 ns) take it unchanged.
    """
    out = np.empty((gs.size, 4))
    pos = np.clip(np.searchsorted(ts, gs, side="right") - 1, 0, ts.size - 2)
    exact_lo = np.abs(ts[pos] - gs) <= 1e-9
    exact_hi = np.abs(ts[pos + 1] - gs) <= 1e-9
    out[exact_lo] = qs[pos[exact_lo]]
    out[exact_hi & ~exact_lo] = qs[pos[exact_hi & ~exact_lo] + 1]
    rest = ~(exact_lo | exact_hi)
    if rest.any():
        # the samples bracketing them, in order: np.unique of both indices without its hashing (which
        # took 0.25 s per million samples)
        used = np.zeros(ts.size, dtype=bool)
        used[pos[rest]] = True
        used[pos[rest] + 1] = True
        need = np.flatnonzero(used)
        out[rest] = _slerp(ts[need], qs[need], gs[rest])
    return out


def _slerp(ts: FloatArray, qs: FloatArray, gs: FloatArray) -> FloatArray:
    """SciPy ``Slerp(ts, Rotation.from_quat(qs))(gs).as_quat()`` with the quaternion products in NumPy
    (:mod:`msdata._quat`, the same arithmetic: identical to the bit on SciPy 1.15 and 1.17); ``gs``
    within ``[ts[0], ts[-1]]``, ``ts`` increasing. The step from sample k to k+1 is the rotation vector of
    ``q_k⁻¹ q_{k+1}``; at ``t`` between them ``q_k · exp(α · step)``, α = (t − t_k)/(t_{k+1} − t_k)."""
    from scipy.spatial.transform import Rotation

    q = _quat.normalized(qs)
    step = _quat.rotation_vectors(_quat.product(_quat.inverse(q[:-1]), q[1:]))
    k = np.searchsorted(ts, gs) - 1
    k[gs == ts[0]] = 0
    alpha = (gs - ts[k]) / np.diff(ts)[k]
    return _quat.product(q[k], Rotation.from_rotvec(step[k] * alpha[:, None]).as_quat())


def _segments(t: FloatArray, max_gap_s: float) -> list[tuple[int, int]]:
    """[start, stop) index ranges of ``t`` split at gaps longer than ``max_gap_s``."""
    if t.size < 2:
        return [(0, t.size)]
    dt = np.diff(t)
    nominal = float(np.median(dt))
    cut = np.flatnonzero(dt > max(max_gap_s, 1.5 * nominal) + 1e-9) + 1
    edges = np.concatenate([[0], cut, [t.size]])
    return list(zip(edges[:-1].tolist(), edges[1:].tolist(), strict=True))
