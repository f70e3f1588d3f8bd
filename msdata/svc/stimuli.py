"""Batches of stimuli with observation times, and the SVC model's incidence at those times.

A :class:`Stimuli` holds m head-motion series on one uniform time grid and, for each observed incidence,
the condition it belongs to and the sample at which it was observed (the end of the exposure, or the
times of a time course). :func:`predict_incidence` runs one or several parameter sets on all of them as
one parallel batch and returns the MSI at the observation samples only, so 2-h stimuli at 100 Hz cost
memory for the inputs, not for the outputs.

>>> import numpy as np
>>> from msdata.svc.stimuli import vertical_sine_stimuli, predict_incidence
>>> s = vertical_sine_stimuli([0.2, 0.5], [0.234, 0.444], duration_s=60.0, dt_s=0.05)
>>> s.n_conditions, s.n_observations, s.obs_time_s.tolist()
(2, 2, [60.0, 60.0])
>>> predict_incidence(s, ["inoue2023", "wada2018"]).shape
(2, 2)
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from msdata.errors import ParameterError, describe
from msdata.svc.model import METHODS, as_vectors, check_step, method_code, require_finite, scan_time
from msdata.svc.params import SVCParams, get_msi_params

__all__ = [
    "G_M_S2",
    "ConflictStages",
    "Stimuli",
    "check_stimuli",
    "compute_conflict_stages",
    "make_stimuli",
    "predict_incidence",
    "resolve_param_sets",
    "run_parallel",
    "vertical_sine_stimuli",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
ParamsLike = str | SVCParams | Mapping[str, Any]

G_M_S2 = 9.81
"""Standard gravity used to convert accelerations in g to m/s² (the model's upright rest |f|)."""


@dataclass(frozen=True, eq=False)
class Stimuli:
    """m stimuli on one uniform time grid, and k observations of incidence on them.

    Build it with :func:`make_stimuli` or :func:`vertical_sine_stimuli` (they validate the arrays).

    Attributes
    ----------
    t
        Sample times, (n,), s, uniform, shared by every condition.
    f
        Specific force in head axes (x fwd, y left, z up), (m, n, 3), m/s².
    omega
        Head angular velocity in head axes, (m, n, 3) or (1, n, 3) (one series shared by all, e.g.
        zeros for pure translation), rad/s.
    obs_condition
        Condition (index into the first axis of ``f``) of each observation, (k,).
    obs_index
        Sample index into ``t`` of each observation, (k,).
    labels
        One label per condition, (m,).
    """

    t: FloatArray
    f: FloatArray
    omega: FloatArray
    obs_condition: IntArray
    obs_index: IntArray
    labels: tuple[str, ...]

    @property
    def dt_s(self) -> float:
        """Sample step, s."""
        return float((self.t[-1] - self.t[0]) / (self.t.size - 1))

    @property
    def n_conditions(self) -> int:
        """Number of stimuli m."""
        return int(self.f.shape[0])

    @property
    def n_observations(self) -> int:
        """Number of observations k."""
        return int(self.obs_index.size)

    @property
    def obs_time_s(self) -> FloatArray:
        """Time of each observation, (k,), s (the sample the model is read at)."""
        return np.asarray(self.t[self.obs_index])

    def omega_index(self) -> IntArray:
        """For each condition the index of its ω series in ``omega`` (all 0 when ω is shared)."""
        if self.omega.shape[0] == 1:
            return np.zeros(self.n_conditions, dtype=np.int64)
        return np.arange(self.n_conditions, dtype=np.int64)


def make_stimuli(
    t: ArrayLike,
    f: ArrayLike,
    omega: ArrayLike | None = None,
    obs_times_s: Sequence[ArrayLike] | None = None,
    labels: Sequence[str] | None = None,
) -> Stimuli:
    """Validate a batch of stimuli and its observation times.

    Parameters
    ----------
    t
        Sample times, (n,), s, uniform (relative tolerance 1e-6 of the step), n ≥ 2.
    f
        Specific force in head axes (x fwd, y left, z up), (m, n, 3) or (n, 3) for one condition, m/s².
        Each series starts at the rest equilibrium of its first sample (as ``simulate(g0=None)``).
    omega
        Head angular velocity, same shape as ``f`` or (n, 3) shared by all conditions, rad/s;
        ``None`` (default): ω = 0 (pure translation).
    obs_times_s
        Per condition, the times at which incidence was observed, s (1-D, each in [t[0], t[-1]]; the
        model is read at the nearest sample). ``None`` (default): one observation per condition at the
        end, ``t[-1]``.
    labels
        One label per condition (default ``"c0"``, ``"c1"``, …).

    Returns
    -------
    Stimuli

    Raises
    ------
    ParameterError
        Non-uniform or too short ``t``; wrong shapes; non-finite values; observation times outside the
        record or a list whose length is not the number of conditions.
    """
    ta, step = _uniform_time(t)
    n = ta.size
    fa = as_vectors("f", "m/s²", f, n, check_finite=False)
    if fa.ndim == 2:
        fa = fa[None]
    require_finite("f", fa)
    m = fa.shape[0]
    wa = np.zeros((1, n, 3)) if omega is None else _omega(omega, n, m)
    labs = _labels(labels, m)
    cond, idx = _observations(obs_times_s, ta, step, m)
    return Stimuli(
        t=ta,
        f=np.ascontiguousarray(fa),
        omega=np.ascontiguousarray(wa),
        obs_condition=cond,
        obs_index=idx,
        labels=labs,
    )


def _uniform_time(t: ArrayLike) -> tuple[FloatArray, float]:
    ta, step, dev, kdev, tol = scan_time(t)
    if dev > tol:
        raise ParameterError(
            describe(
                "sample times are not uniform",
                field="t",
                expected=f"a constant step (mean {step:.9g} s, tolerance {tol:.3g} s)",
                found=f"largest deviation {dev:.6g} s at t[{kdev}] -> t[{kdev + 1}]",
                fix="resample first (msdata.svc.resample_input)",
            )
        )
    return ta, step


def _omega(omega: ArrayLike, n: int, m: int) -> FloatArray:
    """ω as (1, n, 3) (shared) or (m, n, 3)."""
    wa = as_vectors("omega", "rad/s", omega, n)
    if wa.ndim == 2:
        wa = wa[None]
    if wa.shape[0] not in (1, m):
        raise ParameterError(
            describe(
                "omega and f hold different numbers of conditions",
                field="omega",
                expected=f"(n, 3), (1, n, 3) or ({m}, {n}, 3)",
                found=str(wa.shape),
            )
        )
    return wa


def _labels(labels: Sequence[str] | None, m: int) -> tuple[str, ...]:
    if labels is None:
        return tuple(f"c{i}" for i in range(m))
    labs = tuple(str(x) for x in labels)
    if len(labs) != m:
        raise ParameterError(
            describe(
                "one label per condition needed",
                field="labels",
                expected=f"{m} labels",
                found=f"{len(labs)}",
            )
        )
    return labs


def _observations(
    obs_times_s: Sequence[ArrayLike] | None, t: FloatArray, step: float, m: int
) -> tuple[IntArray, IntArray]:
    """(condition, sample index) of every observation, in condition order then time order given."""
    n = t.size
    if obs_times_s is None:
        return np.arange(m, dtype=np.int64), np.full(m, n - 1, dtype=np.int64)
    if len(obs_times_s) != m:
        raise ParameterError(
            describe(
                "observation times do not match the conditions",
                field="obs_times_s",
                expected=f"one sequence of times per condition ({m})",
                found=f"{len(obs_times_s)} sequences",
            )
        )
    conds: list[IntArray] = []
    idxs: list[IntArray] = []
    for i, times in enumerate(obs_times_s):
        ti = np.atleast_1d(np.asarray(times, dtype=np.float64))
        lo, hi = t[0] - 0.5 * step, t[-1] + 0.5 * step
        bad = ~np.isfinite(ti) | (ti < lo) | (ti > hi)
        if ti.ndim != 1 or ti.size == 0 or bad.any():
            raise ParameterError(
                describe(
                    "observation times outside the record",
                    field=f"obs_times_s[{i}]",
                    expected=f"a non-empty 1-D list of times in [{t[0]:.6g}, {t[-1]:.6g}] s",
                    found=repr(ti.tolist()[:5]),
                )
            )
        k = np.clip(np.rint((ti - t[0]) / step).astype(np.int64), 0, n - 1)
        conds.append(np.full(k.size, i, dtype=np.int64))
        idxs.append(k)
    return np.concatenate(conds), np.concatenate(idxs)


def vertical_sine_stimuli(
    freq_hz: ArrayLike,
    a_rms_g: ArrayLike,
    obs_times_s: Sequence[ArrayLike] | None = None,
    *,
    duration_s: float = 7200.0,
    dt_s: float = 0.01,
    labels: Sequence[str] | None = None,
) -> Stimuli:
    """Sinusoidal vertical oscillation, upright head, ω = 0 (the vertical-motion simulator studies).

    f(t) = (0, 0, g + √2·a_rms·g·sin(2π f t)) m/s² with g = 9.81 m/s², for t = 0, dt, …, duration.

    Parameters
    ----------
    freq_hz
        Oscillation frequency of each condition, (m,), Hz, > 0.
    a_rms_g
        RMS vertical acceleration of each condition, (m,), in g (9.81 m/s²), ≥ 0.
    obs_times_s
        Per condition the observation times, s (default: the end of the exposure).
    duration_s
        Exposure, s (default 2 h).
    dt_s
        Sample step = integration step, s (default 0.01, the author's reference step).
    labels
        Condition labels (default ``"0.2 Hz 0.234 g"``).

    Returns
    -------
    Stimuli
    """
    fr, ar = _sine_conditions(freq_hz, a_rms_g)
    step = check_step(dt_s)
    dur = float(duration_s)
    if not (math.isfinite(dur) and dur >= step):
        raise ParameterError(
            describe(
                "invalid exposure", field="duration_s", expected=f">= dt_s = {step:g} s", found=repr(dur)
            )
        )
    t = np.arange(round(dur / step) + 1) * step
    f = np.zeros((fr.size, t.size, 3))
    for i in range(fr.size):
        f[i, :, 2] = G_M_S2 + math.sqrt(2.0) * ar[i] * G_M_S2 * np.sin(2.0 * np.pi * fr[i] * t)
    labs = labels if labels is not None else [f"{x:g} Hz {y:g} g" for x, y in zip(fr, ar, strict=True)]
    return make_stimuli(t, f, None, obs_times_s, labs)


def _sine_conditions(freq_hz: ArrayLike, a_rms_g: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """The frequencies (Hz, > 0) and RMS accelerations (g, ≥ 0) of the sine conditions, paired."""
    fr = np.atleast_1d(np.asarray(freq_hz, dtype=np.float64))
    ar = np.atleast_1d(np.asarray(a_rms_g, dtype=np.float64))
    if fr.ndim != 1 or fr.shape != ar.shape or fr.size == 0:
        raise ParameterError(
            describe(
                "frequencies and accelerations do not pair up",
                field="a_rms_g",
                expected=f"a 1-D array of the shape of freq_hz {fr.shape}",
                found=str(ar.shape),
            )
        )
    if not (np.all(np.isfinite(fr)) and np.all(fr > 0) and np.all(np.isfinite(ar)) and np.all(ar >= 0)):
        raise ParameterError(
            describe(
                "invalid sine condition",
                field="freq_hz / a_rms_g",
                expected="finite frequencies > 0 Hz and RMS accelerations ≥ 0 g",
                found=f"{fr.tolist()} Hz, {ar.tolist()} g",
            )
        )
    return fr, ar


def resolve_param_sets(params: ParamsLike | Sequence[ParamsLike]) -> list[SVCParams]:
    """One or several parameter sets (names, :class:`SVCParams`, mappings) → validated sets.

    Raises
    ------
    ParameterError
        Unknown name (the message lists the known sets), invalid values, an empty list.
    """
    if isinstance(params, str | SVCParams | Mapping):
        items: list[ParamsLike] = [params]
    else:
        items = list(params)
    if not items:
        raise ParameterError(
            describe("no parameter set given", field="params", expected="at least one set", found="[]")
        )
    return [get_msi_params(p) for p in items]


def check_stimuli(stimuli: Any) -> Stimuli:
    """``stimuli`` if it is a :class:`Stimuli`, else a :class:`~msdata.errors.ParameterError`."""
    if not isinstance(stimuli, Stimuli):
        raise ParameterError(
            describe(
                "stimuli of an unsupported type",
                field="stimuli",
                expected="a msdata.svc.stimuli.Stimuli (make_stimuli, vertical_sine_stimuli, "
                "validation.published_stimuli)",
                found=type(stimuli).__name__,
            )
        )
    return stimuli


def _threads(n_jobs: int) -> int:
    import numba

    if not isinstance(n_jobs, int | np.integer) or isinstance(n_jobs, bool) or n_jobs == 0 or n_jobs < -1:
        raise ParameterError(
            describe(
                "invalid n_jobs",
                field="n_jobs",
                expected="a positive int or -1 (all cores)",
                found=repr(n_jobs),
            )
        )
    avail = int(numba.config.NUMBA_NUM_THREADS)  # type: ignore[attr-defined]
    return avail if n_jobs == -1 else min(int(n_jobs), avail)


def run_parallel(n_jobs: int, kernel: Any, *args: Any) -> None:
    """Call a numba ``prange`` kernel on ``n_jobs`` threads (restoring the previous thread count)."""
    import numba

    threads = _threads(n_jobs)
    prev = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        kernel(*args)
    finally:
        numba.set_num_threads(prev)


def predict_incidence(
    stimuli: Stimuli,
    params: ParamsLike | Sequence[ParamsLike],
    *,
    method: Literal["rk4", "euler"] = "rk4",
    n_jobs: int = -1,
) -> FloatArray:
    """The model's MSI at every observation, for one or several parameter sets, as one batch.

    Every (set, condition) pair is one series of a parallel batch, integrated by the same kernel as
    :func:`~msdata.svc.simulate` (the values are bit-identical to ``simulate(t, omega_i, f_i, params,
    method).msi[obs_index]``, g0 = the first sample of ``f_i``).

    Parameters
    ----------
    stimuli
        The conditions and observation samples (:func:`make_stimuli`).
    params
        A parameter set or a list of them (names, :class:`~msdata.svc.SVCParams`, mappings).
    method
        ``"rk4"`` (default, accurate) or ``"euler"`` (the author's reference scheme).
    n_jobs
        Threads (numba), -1 = all cores numba may use.

    Returns
    -------
    numpy.ndarray
        Predicted incidence, (n_sets, k), %.
    """
    check_stimuli(stimuli)
    sets = resolve_param_sets(params)
    code = method_code(method)
    samples, pos = np.unique(stimuli.obs_index, return_inverse=True)
    ns, m = len(sets), stimuli.n_conditions
    i_p = np.repeat(np.arange(ns, dtype=np.int64), m)
    i_f = np.tile(np.arange(m, dtype=np.int64), ns)
    i_w = stimuli.omega_index()[i_f]
    parr = np.ascontiguousarray(np.stack([p.as_array() for p in sets]))
    out = np.empty((ns * m, samples.size))
    from msdata.svc import _kernels

    run_parallel(
        n_jobs, _kernels.run_batch_sampled, stimuli.omega, stimuli.f, stimuli.dt_s, parr, code,
        i_w, i_f, i_p, samples.astype(np.int64), out,
    )  # fmt: skip
    per_series = out.reshape(ns, m, samples.size)
    return np.ascontiguousarray(per_series[:, stimuli.obs_condition, pos.reshape(-1)])


@dataclass(frozen=True, eq=False)
class ConflictStages:
    """The conflict |Δv|² at every integration stage of every step of each stimulus (for one set of the
    gains that shape the conflict), from which the MSI for any b, τ_I, P follows cheaply
    (:meth:`incidence`): the scheme's own stage values, with the scheme's step on the linear MSI lag
    written as its 2 × 2 recursion (same numbers as a full run to ~1e-13 relative, see the tests)."""

    stimuli: Stimuli
    base: SVCParams
    method: str
    stages: FloatArray  # (m, n - 1, 4) for rk4, (m, n - 1, 1) for euler, (m/s²)²

    def incidence(self, lag: ArrayLike, *, n_jobs: int = -1, scale2: ArrayLike | None = None) -> FloatArray:
        """MSI at the observations for rows ``(b [m/s²], τ_I [s], P [%])`` of ``lag`` (s, 3) → (s, k) %.

        ``scale2`` (m,) multiplies each stimulus's |Δv|² (for pure translation the model is linear, so a
        stimulus scaled by c has c² times the |Δv|²); default 1.
        """
        from msdata.svc import _kernels

        la = np.atleast_2d(np.asarray(lag, dtype=np.float64))
        st = self.stimuli
        samples, pos = np.unique(st.obs_index, return_inverse=True)
        m = st.n_conditions
        sc = np.ones(m) if scale2 is None else np.ascontiguousarray(scale2, dtype=np.float64)
        taus, which = np.unique(la[:, 1], return_inverse=True)
        code = METHODS[self.method]
        mats = [_kernels.lag_recursion(float(tau), st.dt_s, code) for tau in taus]
        blocks = [_kernels.lag_block_weights(ph, ga) for ph, ga in mats]
        rows = np.column_stack([1.0 / la[:, 0] ** 2, la[:, 2], which.reshape(-1).astype(np.float64)])
        out = np.empty((la.shape[0], m, samples.size))
        run_parallel(
            n_jobs, _kernels.msi_from_stages, self.stages,
            np.stack([mt[0] for mt in mats]), np.stack([mt[1] for mt in mats]),
            np.stack([b[0] for b in blocks]), np.stack([b[1] for b in blocks]),
            np.ascontiguousarray(rows), sc, samples.astype(np.int64), out,
        )  # fmt: skip
        return np.ascontiguousarray(out[:, st.obs_condition, pos.reshape(-1)])


def compute_conflict_stages(
    stimuli: Stimuli, params: ParamsLike, *, method: Literal["rk4", "euler"] = "rk4", n_jobs: int = -1
) -> ConflictStages:
    """Run the model once per stimulus and keep the stage conflicts (memory: 4 floats per sample and
    stimulus with ``rk4``, 1 with ``euler``). b, τ_I and P of ``params`` do not matter here."""
    from msdata.svc import _kernels

    check_stimuli(stimuli)
    p = get_msi_params(params)
    code = method_code(method)
    m, n = stimuli.n_conditions, stimuli.t.size
    stages = np.empty((m, n - 1, 4 if code == 1 else 1))
    run_parallel(
        n_jobs, _kernels.conflict_stages_batch, stimuli.omega, stimuli.f, stimuli.dt_s, p.as_array(),
        code, stimuli.omega_index(), stages,
    )  # fmt: skip
    return ConflictStages(stimuli=stimuli, base=p, method=method, stages=stages)
