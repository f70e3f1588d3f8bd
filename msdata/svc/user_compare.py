"""The SVC model against a user's own data (:mod:`msdata.svc.user_data`): predictions at the
observations, the model's MSI(t) curves, and for time-to-event files the Kaplan–Meier comparison of
:mod:`msdata.svc.survival` per condition and in total.

All of a file's conditions × parameter sets run as one batch (:func:`~msdata.svc.stimuli.predict_incidence`),
reading the model at the union of every time needed (observations, curve grid, event times and Δ before
them, censoring times, the end of follow-up), each at the nearest sample of the integration grid.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import NDArray

from msdata.svc.params import SVCParams
from msdata.svc.stimuli import Stimuli, predict_incidence
from msdata.svc.survival import censored_log_likelihood, km_distance
from msdata.svc.user_data import UserCondition, UserData, user_stimuli

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "CURVE_STEP_MIN",
    "RESOLUTION_MIN",
    "SURVIVAL_COLUMNS",
    "UserComparison",
    "compare_user_data",
    "user_fit_data",
]

FloatArray = NDArray[np.float64]

RESOLUTION_MIN = 1.0
"""Δ of the censored log-likelihood: event times are taken as known to the minute (an event at t is an
event in (t − Δ, t])."""

CURVE_STEP_MIN = 0.5
"""Step of the model's MSI(t) curves, min."""

SURVIVAL_COLUMNS = (
    "dataset", "params", "condition", "n", "n_events", "n_censored", "n_event_times", "rmse_km_pct",
    "mean_error_km_pct", "max_abs_km_pct", "n_in_band", "loglik", "loglik_km", "n_floored",
    "resolution_min",
)  # fmt: skip
"""Columns of :attr:`UserComparison.survival` (definitions in :mod:`msdata.svc.survival`)."""


@dataclass(frozen=True, eq=False)
class UserComparison:
    """Output of :func:`compare_user_data`.

    Attributes
    ----------
    conditions
        One row per observation × set: :meth:`UserData.observations`' columns, ``params``,
        ``predicted_pct``, ``error_pct`` (predicted − observed, percentage points); for a time-to-event
        file the observations are the Kaplan–Meier cumulative incidence at the distinct event times.
    curves
        The model's MSI(t): ``dataset``, ``params``, ``condition``, ``t_min`` (every
        :data:`CURVE_STEP_MIN` from 0 to the condition's exposure), ``predicted_pct``.
    survival
        Time-to-event files only (else ``None``): one row per condition × set and one per set with
        ``condition`` = ``"all"`` (sums of counts and ℓ, the RMSE over all event times, the largest
        distance); :data:`SURVIVAL_COLUMNS`.
    """

    conditions: pd.DataFrame
    curves: pd.DataFrame
    survival: pd.DataFrame | None


def _times_needed(c: UserCondition, obs_s: FloatArray, step_s: float, res_s: float) -> FloatArray:
    grid = np.arange(0.0, c.duration_s + 1e-9, step_s)
    extra = [obs_s, grid, [c.duration_s]]
    if c.time_s.size:
        ev = c.time_s[c.event]
        extra += [ev, np.maximum(ev - res_s, 0.0), c.time_s[~c.event], [float(c.time_s.max())]]
    return np.unique(np.concatenate([np.asarray(x, dtype=np.float64) for x in extra]))


class _Lookup:
    """MSI of set s at time x of condition i, from one batch read at the union of needed times."""

    def __init__(self, times: list[FloatArray], pred: FloatArray) -> None:
        self.times = times
        self.offsets = np.concatenate([[0], np.cumsum([t.size for t in times])])
        self.pred = pred

    def __call__(self, s: int, i: int, x: Any) -> FloatArray:
        k = np.searchsorted(self.times[i], np.asarray(x, dtype=np.float64))
        return np.asarray(self.pred[s, self.offsets[i] + k])


def _survival_rows(
    data: UserData, sets: Sequence[SVCParams], msi: _Lookup, res_s: float
) -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = []
    for s, p in enumerate(sets):
        per: list[dict[str, Any]] = []
        errs: list[FloatArray] = []
        for i, c in enumerate(data.conditions):
            km = c.kaplan_meier()
            at = msi(s, i, km.times)
            d = km_distance(km, at, float(msi(s, i, km.follow_up)))
            ev, ce = c.time_s[c.event], c.time_s[~c.event]
            ll, floored = censored_log_likelihood(
                msi(s, i, ev) / 100.0, msi(s, i, np.maximum(ev - res_s, 0.0)) / 100.0, msi(s, i, ce) / 100.0
            )
            f_km = [1.0 - km.survival_at(x) for x in (ev, np.maximum(ev - res_s, 0.0), ce)]
            ll_km, _ = censored_log_likelihood(*f_km)
            errs.append(at - km.incidence_pct())
            per.append(
                {"dataset": data.name, "params": p.name, "condition": c.label, "n": c.n,
                 "n_events": int(c.event.sum()), "n_censored": int((~c.event).sum())}
                | d
                | {"loglik": ll, "loglik_km": ll_km, "n_floored": floored, "resolution_min": res_s / 60.0}
            )  # fmt: skip
        e = np.concatenate(errs)
        summed = (
            "n",
            "n_events",
            "n_censored",
            "n_event_times",
            "n_in_band",
            "loglik",
            "loglik_km",
            "n_floored",
        )
        total: dict[str, Any] = {k: sum(r[k] for r in per) for k in summed}
        total |= {
            "dataset": data.name, "params": p.name, "condition": "all",
            "rmse_km_pct": float(np.sqrt(np.mean(e**2))) if e.size else float("nan"),
            "mean_error_km_pct": float(np.mean(e)) if e.size else float("nan"),
            "max_abs_km_pct": max(r["max_abs_km_pct"] for r in per), "resolution_min": res_s / 60.0,
        }  # fmt: skip
        rows.extend([*per, total])
    return rows


def _curves(data: UserData, sets: Sequence[SVCParams], msi: _Lookup) -> pd.DataFrame:
    """The model's MSI(t) every :data:`CURVE_STEP_MIN` over each condition's exposure."""
    import pandas as pd

    frames = []
    for s, p in enumerate(sets):
        for i, c in enumerate(data.conditions):
            grid = np.arange(0.0, c.duration_s + 1e-9, CURVE_STEP_MIN * 60.0)
            frames.append(
                pd.DataFrame({"dataset": data.name, "params": p.name, "condition": c.label,
                              "t_min": grid / 60.0, "predicted_pct": msi(s, i, grid)})
            )  # fmt: skip
    return pd.concat(frames, ignore_index=True)


def compare_user_data(
    data: UserData,
    sets: Sequence[SVCParams],
    *,
    method: Literal["rk4", "euler"] = "rk4",
    dt_s: float = 0.01,
    n_jobs: int = -1,
    resolution_min: float = RESOLUTION_MIN,
) -> UserComparison:
    """Run the sets on a user data file's conditions (one batch) and compare (module docstring).

    Parameters
    ----------
    data
        :func:`~msdata.svc.user_data.read_user_data`.
    sets
        Validated MSI parameter sets (distinct names).
    method, dt_s, n_jobs
        Integration method, step (s), threads.
    resolution_min
        Δ of the censored log-likelihood, min (:data:`RESOLUTION_MIN`).

    Returns
    -------
    UserComparison
    """
    import pandas as pd

    obs = data.observations()
    res_s = float(resolution_min) * 60.0
    base = user_stimuli(data, dt_s=dt_s)
    obs_s = [base.t[base.obs_index[base.obs_condition == i]] for i in range(len(data.conditions))]
    times = [_times_needed(c, obs_s[i], CURVE_STEP_MIN * 60.0, res_s) for i, c in enumerate(data.conditions)]
    stim = user_stimuli(data, dt_s=dt_s, obs_times_s=times)
    msi = _Lookup(times, predict_incidence(stim, list(sets), method=method, n_jobs=n_jobs))
    frames = []
    t_obs = base.t[base.obs_index]
    for s, p in enumerate(sets):
        pred = np.array([float(msi(s, int(i), t)) for i, t in zip(base.obs_condition, t_obs, strict=True)])
        tab = obs.copy()
        tab.insert(1, "params", p.name)
        tab["predicted_pct"] = pred
        tab["error_pct"] = pred - tab["observed_pct"].to_numpy()
        frames.append(tab)
    survival = None
    if data.kind == "time_to_event":
        survival = pd.DataFrame(_survival_rows(data, sets, msi, res_s), columns=list(SURVIVAL_COLUMNS))
    return UserComparison(
        conditions=pd.concat(frames, ignore_index=True),
        curves=_curves(data, sets, msi),
        survival=survival,
    )


def user_fit_data(data: UserData, *, dt_s: float = 0.01) -> tuple[Stimuli, FloatArray]:
    """Stimuli and observed values for :func:`~msdata.svc.fit` on a user file: the observations of
    :meth:`UserData.observations` (for time-to-event files the Kaplan–Meier cumulative incidence at the
    distinct event times, fitted as a time course)."""
    return user_stimuli(data, dt_s=dt_s), data.observations()["observed_pct"].to_numpy(dtype=np.float64)
