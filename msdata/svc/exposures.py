"""Exposures with physical boundaries and observations on them: what a fit to a person's ratings needs.

An :class:`ExposureStimuli` holds m recorded exposures (each its own uniform time grid, head-frame input,
gravity in head axes at the start and during the rest after it) and k observations of the model's output
(e.g. MISC ratings) at times during the motion or the rest. :func:`predict_exposures` runs parameter sets
on them exactly as :func:`msdata.svc.simulate_exposure` does with fixed rest steps (the values are those
of ``simulate_exposure(..., rest_scheme="fixed").at(times)``); :func:`compute_symptom_stages` is the fast
path of a MISC fit: the sensory model once per exposure, then only the symptom stage per parameter set,
redoing those steps one by one (the adaptive rest, ``simulate_exposure``'s default, differs from them by
a few 1e-8 relative; the fits keep the fixed steps so that both paths give the same numbers).

>>> import numpy as np
>>> t = np.arange(0, 30, 0.05)
>>> f = np.tile([0.0, 0.0, 9.81], (t.size, 1)); f[:, 1] = 3.0 * np.sin(2 * np.pi * 0.2 * t)
>>> up = [0.0, 0.0, 9.81]
>>> s = make_exposure_stimuli([t], [np.zeros_like(f)], [f], g0=[up], rest_f=[up],
...                           obs_times_s=[[30.0, 120.0]], rest_s=300.0)
>>> s.n_conditions, s.n_observations
(1, 2)
>>> fast = compute_symptom_stages(s, "inoue2025_misc").output([[1.9, 5.97, 23.9, 277.0]])
>>> full = predict_exposures(s, "inoue2025_misc")
>>> bool(np.allclose(fast, full, rtol=1e-9, atol=1e-10))
True
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from msdata.errors import ParameterError, describe
from msdata.svc.exposure import DEFAULT_REST_DT_S, nearest_output_index, rest_times, simulate_exposure
from msdata.svc.model import as_vectors, method_code, require_finite, scan_time
from msdata.svc.params import MISCParams, ModelParams, SVCParams, get_params

__all__ = [
    "SYMPTOM_FIELDS",
    "ExposureStimuli",
    "SymptomStages",
    "compute_symptom_stages",
    "make_exposure_stimuli",
    "predict_exposures",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
ParamsLike = str | ModelParams | Mapping[str, Any]

PARALLEL_MIN_STEPS = 5_000_000
"""Smallest batch (parameter rows × integration steps) that :meth:`SymptomStages.output` spreads over
threads."""

SYMPTOM_FIELDS: tuple[str, ...] = ("b_m_s2", "K", "beta1_s", "beta2_s")
"""MISC fields that do not change the conflict |Δv| (the Hill constant and the symptom stage): a MISC
fit of only these takes the fast path (:func:`compute_symptom_stages`)."""


@dataclass(frozen=True, eq=False)
class ExposureStimuli:
    """m exposures (motion, then rest) and k observations of the model's output on them.

    Build it with :func:`make_exposure_stimuli` (it validates everything).

    Attributes
    ----------
    t, omega, f
        Per exposure: uniform sample times (n_i,), s; head angular velocity (n_i, 3), rad/s; specific
        force (n_i, 3), m/s²; head axes x fwd, y left, z up.
    g0
        Gravity (upward) in head axes at each exposure's first sample, (m, 3), m/s²: the model starts at
        its rest equilibrium.
    rest_f
        Specific force during each exposure's rest, (m, 3), m/s² (ω = 0 there).
    rest_s
        Rest simulated after every exposure, s.
    obs_condition
        Exposure (index) of each observation, (k,).
    obs_time_s
        Time of each observation on its exposure's time axis (that of ``t``), s: during the motion or
        the rest. The model is read at the nearest model sample (:meth:`msdata.svc.Exposure.at`).
    labels
        One label per exposure.
    """

    t: tuple[FloatArray, ...]
    omega: tuple[FloatArray, ...]
    f: tuple[FloatArray, ...]
    g0: FloatArray
    rest_f: FloatArray
    rest_s: float
    obs_condition: IntArray
    obs_time_s: FloatArray
    labels: tuple[str, ...]

    @property
    def n_conditions(self) -> int:
        """Number of exposures m."""
        return len(self.t)

    @property
    def n_observations(self) -> int:
        """Number of observations k."""
        return int(self.obs_time_s.size)


def _gravities(name: str, v: ArrayLike, m: int) -> FloatArray:
    try:
        a = np.asarray(v, dtype=np.float64).reshape(m, 3)
    except (TypeError, ValueError):
        a = np.full((m, 3), np.nan)
    if not (np.all(np.isfinite(a)) and np.all(np.linalg.norm(a, axis=1) > 0)):
        raise ParameterError(
            describe(
                f"{name} is not one usable gravity vector per exposure",
                field=name,
                expected=f"({m}, 3) finite non-zero vectors in head axes, m/s² (upright: (0, 0, 9.81))",
                found=repr(v)[:80],
            )
        )
    return a


def _exposure_input(i: int, t: ArrayLike, omega: ArrayLike, f: ArrayLike) -> tuple[FloatArray, ...]:
    ta, step, dev, kdev, tol = scan_time(t)
    if dev > tol:
        raise ParameterError(
            describe(
                "sample times are not uniform",
                field=f"t[{i}]",
                expected=f"a constant step (mean {step:.9g} s, tolerance {tol:.3g} s)",
                found=f"largest deviation {dev:.6g} s at t[{kdev}] -> t[{kdev + 1}]",
                fix="resample first (msdata.svc.resample_input)",
            )
        )
    w = as_vectors(f"omega[{i}]", "rad/s", omega, ta.size, check_finite=False)
    fa = as_vectors(f"f[{i}]", "m/s²", f, ta.size, check_finite=False)
    if w.ndim != 2 or fa.ndim != 2:
        raise ParameterError(
            describe(
                "one exposure per list entry",
                field=f"f[{i}]",
                expected=f"({ta.size}, 3) arrays",
                found=f"omega {w.shape}, f {fa.shape}",
            )
        )
    require_finite(f"omega[{i}]", w)
    require_finite(f"f[{i}]", fa)
    return ta, np.ascontiguousarray(w), np.ascontiguousarray(fa)


def make_exposure_stimuli(
    t: Sequence[ArrayLike],
    omega: Sequence[ArrayLike],
    f: Sequence[ArrayLike],
    *,
    g0: ArrayLike,
    rest_f: ArrayLike,
    obs_times_s: Sequence[ArrayLike],
    rest_s: float = 1500.0,
    labels: Sequence[str] | None = None,
) -> ExposureStimuli:
    """Validate m exposures and the observation times on each.

    Parameters
    ----------
    t, omega, f
        One entry per exposure: uniform times (n_i,) (n_i ≥ 2), s; head angular velocity and specific
        force (n_i, 3) in head axes, rad/s and m/s² (as :func:`msdata.svc.simulate_exposure`).
    g0, rest_f
        Per exposure the gravity in head axes at the first sample and the specific force held during the
        rest, (m, 3), m/s².
    obs_times_s
        Per exposure the observation times, s, on that exposure's time axis, in [t[0], t[-1] + rest_s].
    rest_s
        Rest after each exposure, s (≥ 0).
    labels
        One label per exposure (default ``"e0"``, ``"e1"``, …).

    Returns
    -------
    ExposureStimuli

    Raises
    ------
    ParameterError
        Lists of different lengths, non-uniform or too short times, wrong shapes, non-finite values, an
        observation outside its exposure and rest.
    """
    m = _exposure_count(t, omega, f, obs_times_s)
    rest = _rest_duration(rest_s)
    inputs = [_exposure_input(i, t[i], omega[i], f[i]) for i in range(m)]
    conds, times = _observation_times(obs_times_s, [x[0] for x in inputs], rest)
    labs = _labels(labels, m)
    return ExposureStimuli(
        t=tuple(x[0] for x in inputs),
        omega=tuple(x[1] for x in inputs),
        f=tuple(x[2] for x in inputs),
        g0=_gravities("g0", g0, m),
        rest_f=_gravities("rest_f", rest_f, m),
        rest_s=rest,
        obs_condition=np.concatenate(conds),
        obs_time_s=np.concatenate(times),
        labels=labs,
    )


def _exposure_count(
    t: Sequence[ArrayLike],
    omega: Sequence[ArrayLike],
    f: Sequence[ArrayLike],
    obs_times_s: Sequence[ArrayLike],
) -> int:
    """The number of exposures m, one entry each in every list (at least one)."""
    m = len(t)
    if not (m and len(omega) == m and len(f) == m and len(obs_times_s) == m):
        raise ParameterError(
            describe(
                "exposure lists of different lengths",
                field="t, omega, f, obs_times_s",
                expected="one entry per exposure in each (at least one exposure)",
                found=f"{len(t)}, {len(omega)}, {len(f)}, {len(obs_times_s)} entries",
            )
        )
    return m


def _rest_duration(rest_s: float) -> float:
    rest = float(rest_s)
    if not (math.isfinite(rest) and rest >= 0):
        raise ParameterError(
            describe("invalid rest duration", field="rest_s", expected="≥ 0 s", found=repr(rest_s))
        )
    return rest


def _observation_times(
    obs_times_s: Sequence[ArrayLike], times_s: list[FloatArray], rest: float
) -> tuple[list[IntArray], list[FloatArray]]:
    """Per exposure its index per observation and the observation times, each checked to lie in
    [t[0] − dt/2, t[-1] + rest] of the exposure's sample times ``times_s``."""
    conds, times = [], []
    for i, obs in enumerate(obs_times_s):
        ti = np.atleast_1d(np.asarray(obs, dtype=np.float64))
        ta = times_s[i]
        half = 0.5 * (ta[1] - ta[0])
        bad = ~np.isfinite(ti) | (ti < ta[0] - half) | (ti > ta[-1] + rest + 1e-9 * max(1.0, rest))
        if ti.ndim != 1 or ti.size == 0 or bad.any():
            raise ParameterError(
                describe(
                    "observation times outside the exposure and its rest",
                    field=f"obs_times_s[{i}]",
                    expected=f"a non-empty 1-D list of times in [{ta[0]:.6g}, {ta[-1] + rest:.6g}] s",
                    found=repr(ti[bad].tolist()[:5] if ti.ndim == 1 and bad.any() else ti.tolist()[:5]),
                )
            )
        conds.append(np.full(ti.size, i, dtype=np.int64))
        times.append(ti)
    return conds, times


def _labels(labels: Sequence[str] | None, m: int) -> tuple[str, ...]:
    labs = tuple(str(x) for x in labels) if labels is not None else tuple(f"e{i}" for i in range(m))
    if len(labs) != m:
        raise ParameterError(
            describe(
                "one label per exposure needed", field="labels", expected=f"{m} labels", found=f"{len(labs)}"
            )
        )
    return labs


def check_exposures(stimuli: Any) -> ExposureStimuli:
    """``stimuli`` if it is an :class:`ExposureStimuli`, else a :class:`~msdata.errors.ParameterError`."""
    if not isinstance(stimuli, ExposureStimuli):
        raise ParameterError(
            describe(
                "stimuli of an unsupported type",
                field="stimuli",
                expected="a msdata.svc.exposures.ExposureStimuli (make_exposure_stimuli)",
                found=type(stimuli).__name__,
            )
        )
    return stimuli


def predict_exposures(
    stimuli: ExposureStimuli,
    params: ParamsLike | Sequence[ParamsLike],
    *,
    method: Literal["rk4", "euler"] = "rk4",
) -> FloatArray:
    """The model's output (MSI % or MISC) at every observation for one or several parameter sets.

    Each exposure runs through :func:`msdata.svc.simulate_exposure` (start at the rest equilibrium of its
    ``g0``, the motion, then ``rest_s`` at rest in RK4 steps of 0.05 s, ``rest_scheme="fixed"``, the
    steps :func:`compute_symptom_stages` redoes) and is read with :meth:`~msdata.svc.Exposure.at`.

    Returns
    -------
    numpy.ndarray
        (n_sets, k).
    """
    check_exposures(stimuli)
    method_code(method)
    items = [params] if isinstance(params, str | SVCParams | MISCParams | Mapping) else list(params)
    sets = [get_params(p) for p in items]
    out = np.empty((len(sets), stimuli.n_observations))
    for s, p in enumerate(sets):
        for e in range(stimuli.n_conditions):
            sel = stimuli.obs_condition == e
            if not sel.any():
                continue
            ex = simulate_exposure(
                stimuli.t[e], stimuli.omega[e], stimuli.f[e], g0=stimuli.g0[e], rest_f=stimuli.rest_f[e],
                params=p, rest_s=stimuli.rest_s, method=method, rest_scheme="fixed",
            )  # fmt: skip
            out[s, sel] = ex.at(stimuli.obs_time_s[sel])
    return out


@dataclass(frozen=True, eq=False)
class SymptomStages:
    """The conflict |Δv|² at every integration stage of every step of each exposure of a MISC set, up to
    its last observation, from which MISC for any b, K, β₁, β₂ follows cheaply (:meth:`output`)."""

    stimuli: ExposureStimuli
    base: MISCParams
    method: str
    stages: FloatArray  # (N, 4) rk4 or (N, 1) euler, (m/s²)², every exposure one after the other
    h: FloatArray  # (N,) step of each, s
    smax: FloatArray  # (N,) largest stage conflict from each step to the end of its exposure
    starts: IntArray  # (m + 1,)
    uniform_from: IntArray  # (m,) step of each exposure from which the step size is constant
    obs_start: IntArray  # (m + 1,)
    obs_step: IntArray  # (k,) sorted within each exposure
    order: IntArray  # (k,): position in the sorted observations of each observation as given

    def output(self, rows: ArrayLike, *, n_jobs: int = -1) -> FloatArray:
        """MISC at the observations for rows ``(b [m/s²], K, β₁ [s], β₂ [s])`` → (s, k).

        Batches of less than :data:`PARALLEL_MIN_STEPS` steps in all run on one thread whatever
        ``n_jobs`` says: a few milliseconds of work gain nothing from threads, and lose a lot when the
        machine is busy (a thread waiting for a core)."""
        from msdata.svc import _kernels_fit
        from msdata.svc.stimuli import run_parallel

        ra = np.ascontiguousarray(np.atleast_2d(np.asarray(rows, dtype=np.float64)))
        out = np.empty((ra.shape[0], self.obs_step.size))
        args = (
            self.stages, self.h, self.smax, self.starts, self.uniform_from, ra, self.obs_start, self.obs_step,
            out,
        )  # fmt: skip
        if n_jobs == 1 or ra.shape[0] * self.h.size < PARALLEL_MIN_STEPS:
            _kernels_fit.misc_from_stages(*args)
        else:
            run_parallel(n_jobs, _kernels_fit.misc_from_stages_parallel, *args)
        return np.ascontiguousarray(out[:, self.order])


def _observation_steps(stimuli: ExposureStimuli, e: int, step: float) -> FloatArray:
    """Steps after which each observation of exposure ``e`` is read (the nearest model sample)."""
    t = stimuli.t[e]
    dt = float((t[-1] - t[0]) / (t.size - 1))
    axis = np.concatenate([t, rest_times(float(t[-1]), dt, stimuli.rest_s, step)])
    return np.asarray(nearest_output_index(axis, stimuli.obs_time_s[stimuli.obs_condition == e]))


def _exposure_stages(
    stimuli: ExposureStimuli, e: int, c: Any, code: int, need: int, rest_step: float
) -> tuple[FloatArray, FloatArray]:
    """The stage conflicts and step sizes of exposure ``e`` up to step ``need``: the motion (from the
    rest equilibrium of its ``g0``), the one step of the motion's step to the rest input, then rest
    steps, each part continuing the state of the one before (as :func:`simulate_exposure` does)."""
    from msdata.svc import _kernels_fit, _kernels_misc

    t, w, f = stimuli.t[e], stimuli.omega[e], stimuli.f[e]
    dt = float((t[-1] - t[0]) / (t.size - 1))
    n, nst = t.size, 4 if code == 1 else 1
    rest_f = stimuli.rest_f[e]
    x = _kernels_misc.MISC.rest_state(stimuli.g0[e][None])[0]
    m = min(n - 1, need)
    parts = [(w[: m + 1], f[: m + 1], dt)]
    if need >= n:
        parts.append((np.stack([w[-1], np.zeros(3)]), np.stack([f[-1], rest_f]), dt))
    if need > n:
        parts.append((np.zeros((need - n + 1, 3)), np.tile(rest_f, (need - n + 1, 1)), rest_step))
    blocks, hs = [], []
    for wp, fp, h in parts:
        out = np.empty((wp.shape[0] - 1, nst))
        x = _kernels_fit.stage_conflicts(wp, fp, h, c, x, code, out)
        blocks.append(out)
        hs.append(np.full(out.shape[0], h))
    return np.concatenate(blocks), np.concatenate(hs)


def _suffix_max_and_uniform(
    stages: FloatArray, h: FloatArray, starts: list[int]
) -> tuple[FloatArray, IntArray]:
    """Per step the largest stage conflict from there to the end of its exposure, and per exposure the
    step from which the step size stays constant (what the kernel's unforced jump needs)."""
    smax = np.empty(stages.shape[0])
    uniform = np.zeros(len(starts) - 1, dtype=np.int64)
    for e in range(len(starts) - 1):
        a, b = starts[e], starts[e + 1]
        if b > a:
            smax[a:b] = np.maximum.accumulate(stages[a:b].max(axis=1)[::-1])[::-1]
            changes = np.flatnonzero(h[a:b] != h[b - 1])
            uniform[e] = int(changes[-1]) + 1 if changes.size else 0
    return smax, uniform


def compute_symptom_stages(
    stimuli: ExposureStimuli,
    params: ParamsLike,
    *,
    method: Literal["rk4", "euler"] = "rk4",
) -> SymptomStages:
    """Run the sensory part of a MISC set once per exposure (motion, the step to rest, the rest up to the
    last observation, exactly as :func:`msdata.svc.simulate_exposure`) and keep the stage conflicts.

    Parameters
    ----------
    stimuli
        The exposures and observations (:func:`make_exposure_stimuli`).
    params, method
        A MISC set (its b, K, β₁, β₂ do not matter here); ``"rk4"`` (default) or ``"euler"``.

    Returns
    -------
    SymptomStages
        Memory: 4 floats per step with ``rk4``, 1 with ``euler``, plus the step size.

    Raises
    ------
    ParameterError
        An MSI set, an unknown method, stimuli of another type.
    """
    from msdata.svc import _kernels_misc

    check_exposures(stimuli)
    code = method_code(method)
    p = _misc_set(params)
    c = _kernels_misc.MISC.constants(p.as_array())
    parts, steps, starts, obs_steps, obs_pos = [], [], [0], [], []
    for e in range(stimuli.n_conditions):
        block, h, k, pos = _exposure_part(stimuli, e, c, code)
        parts.append(block)
        steps.append(h)
        starts.append(starts[-1] + block.shape[0])
        obs_steps.append(k)
        obs_pos.append(pos)
    pos = np.concatenate(obs_pos)
    order = np.empty(pos.size, dtype=np.int64)
    order[pos] = np.arange(pos.size)
    counts = [int(np.sum(stimuli.obs_condition == e)) for e in range(stimuli.n_conditions)]
    stages = np.ascontiguousarray(np.concatenate(parts))
    hh = np.ascontiguousarray(np.concatenate(steps))
    smax, uniform = _suffix_max_and_uniform(stages, hh, starts)
    return SymptomStages(
        stimuli=stimuli,
        base=p,
        method=method,
        stages=stages,
        h=hh,
        smax=smax,
        starts=np.asarray(starts, dtype=np.int64),
        uniform_from=uniform,
        obs_start=np.concatenate([[0], np.cumsum(counts)]).astype(np.int64),
        obs_step=np.ascontiguousarray(np.concatenate(obs_steps), dtype=np.int64),
        order=order,
    )


def _misc_set(params: ParamsLike) -> MISCParams:
    p = get_params(params)
    if not isinstance(p, MISCParams):
        raise ParameterError(
            describe(
                "the symptom-stage fast path needs a MISC parameter set",
                field="params",
                expected="a MISCParams set such as 'inoue2025_misc'",
                found=f"{p.name!r}, which predicts {p.quantity!r}",
            )
        )
    return p


def _exposure_part(
    stimuli: ExposureStimuli, e: int, c: Any, code: int
) -> tuple[FloatArray, FloatArray, FloatArray, NDArray[np.intp]]:
    """Exposure ``e``'s stage conflicts and step sizes up to its last observation, and the steps of its
    observations, sorted, with their positions among all observations."""
    t = stimuli.t[e]
    dt = float((t[-1] - t[0]) / (t.size - 1))
    rest_step = (DEFAULT_REST_DT_S if code == 1 else dt) if stimuli.rest_s > 0 else dt
    k = _observation_steps(stimuli, e, rest_step)
    block, h = _exposure_stages(stimuli, e, c, code, int(k.max()) if k.size else 0, rest_step)
    srt = np.argsort(k, kind="stable")
    return block, h, k[srt], np.flatnonzero(stimuli.obs_condition == e)[srt]
