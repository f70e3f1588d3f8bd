"""The SVC model against human data: the published vertical-motion conditions as stimuli, run as one
batch, with per-condition and per-dataset tables.

Stimulus of every condition (the simulator studies of :mod:`msdata.svc.human_data`): ω = 0, upright
head, f(t) = (0, 0, 9.81 + √2·a_rms·9.81·sin(2π f t)) m/s² for 2 h; the 1974 table's mean absolute
accelerations are converted to RMS with π/(2√2) ≈ 1.1107. The model's MSI is read at the observation
times (120 min for the 2-h tables, the listed minutes for the time courses). Conditions that appear in
several tables (the three time courses are cells of the 2-h grid) are simulated once.

>>> res = validate("inoue2023", "mccauley1976_2h", dt_s=0.05)
>>> list(res.summary.columns)  # doctest: +NORMALIZE_WHITESPACE
['dataset', 'params', 'role', 'n_observations', 'rmse_pct', 'mean_error_pct', 'max_abs_error_pct',
 'pearson_r', 'n_within_uncertainty']
>>> round(float(res.summary.rmse_pct[0]), 1)
8.8

:func:`human_data_error` states the absolute scale of one set in a line (the RMSE and mean bias on the
1976 2-h grid, exactly what ``msdata validate`` reports there), memoised per parameter values.

See ``docs/validation.md`` for today's numbers, the figures and the caveats (a vertical-motion
simulator is not a car; incidence is vomiting; ±6 points data uncertainty).
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from msdata.svc.human_data import DATASETS, UNCERTAINTY_PCT, check_datasets, load_observations
from msdata.svc.model import check_step
from msdata.svc.params import MSI_PARAMETER_SETS, PARAMETER_SETS, SVCParams, get_msi_params
from msdata.svc.stimuli import (
    ParamsLike,
    Stimuli,
    compute_conflict_stages,
    predict_incidence,
    resolve_param_sets,
    vertical_sine_stimuli,
)
from msdata.svc.user_compare import compare_user_data
from msdata.svc.user_data import UserData

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "DEFAULT_FIT_DATASET",
    "HumanDataError",
    "ValidationResult",
    "frequency_curves",
    "human_data_error",
    "human_data_error_text",
    "published_stimuli",
    "score",
    "time_course_curves",
    "validate",
]

FloatArray = NDArray[np.float64]

DEFAULT_FIT_DATASET = "mccauley1976_2h"
"""The dataset fits are made on by default (the 1976 2-h grid, 25 conditions)."""

BUNDLED_SET_ERRORS: dict[str, tuple[float, float, int]] = {
    "wada2018": (30.961580766527153, -24.13832713251315, 25),
    "wada2018_driver": (35.35188199601809, -27.886241183863458, 25),
    "inoue2023": (8.801120671253624, 2.359987462257365, 25),
}
"""What :func:`human_data_error` gives for the bundled MSI sets (RMSE, mean bias in percentage points,
conditions; RK4 at 0.01 s), kept so that every MSI table can state it without simulating the 25
conditions for 2 h (``tests/test_svc_validation.py`` recomputes them)."""

DURATION_S = 7200.0


def published_stimuli(
    datasets: str | Iterable[str] | None = None, *, dt_s: float = 0.01, duration_s: float = DURATION_S
) -> tuple[Stimuli, pd.DataFrame]:
    """The published conditions as one batch of stimuli, and their observations.

    Parameters
    ----------
    datasets
        Names of :data:`~msdata.svc.human_data.DATASETS` (default all).
    dt_s
        Sample and integration step, s (default 0.01, the author's reference step).
    duration_s
        Simulated exposure, s (default 2 h; must reach the last observation time).

    Returns
    -------
    stimuli
        One condition per distinct (frequency, RMS acceleration), observations in the order of the
        table's rows.
    observations
        :func:`~msdata.svc.human_data.load_observations` of those datasets (row j ↔ observation j).
    """
    obs = load_observations(datasets)
    keys = list(dict.fromkeys(zip(obs["freq_hz"], obs["a_rms_g"], strict=True)))
    where = {k: i for i, k in enumerate(keys)}
    cond = np.array([where[k] for k in zip(obs["freq_hz"], obs["a_rms_g"], strict=True)], dtype=np.int64)
    times = obs["t_min"].to_numpy() * 60.0
    per_cond = [times[cond == i] for i in range(len(keys))]
    stim = vertical_sine_stimuli(
        [k[0] for k in keys],
        [k[1] for k in keys],
        per_cond,
        duration_s=duration_s,
        dt_s=dt_s,
        labels=[f"{f:g} Hz {a:.4g} g" for f, a in keys],
    )
    index = np.rint(times / stim.dt_s).astype(np.int64)
    return dataclasses.replace(stim, obs_condition=cond, obs_index=index), obs


def score(observed_pct: ArrayLike, predicted_pct: ArrayLike) -> dict[str, float]:
    """Agreement of predictions with observations (percentage points).

    Returns
    -------
    dict
        ``n_observations``; ``rmse_pct`` = √mean((pred − obs)²); ``mean_error_pct`` = mean(pred − obs)
        (> 0: the model over-predicts); ``max_abs_error_pct``; ``pearson_r`` (NaN when either side is
        constant); ``n_within_uncertainty`` = how many |pred − obs| ≤ 6 points.

    >>> score([0, 50, 100], [6, 50, 90])["rmse_pct"]
    6.733003292241386
    """
    o = np.asarray(observed_pct, dtype=np.float64)
    p = np.asarray(predicted_pct, dtype=np.float64)
    e = p - o
    r = float("nan")
    if o.size > 1 and np.std(o) > 0 and np.std(p) > 0:
        r = float(np.corrcoef(o, p)[0, 1])
    return {
        "n_observations": int(o.size),
        "rmse_pct": float(np.sqrt(np.mean(e**2))),
        "mean_error_pct": float(np.mean(e)),
        "max_abs_error_pct": float(np.max(np.abs(e))),
        "pearson_r": r,
        "n_within_uncertainty": int(np.sum(np.abs(e) <= UNCERTAINTY_PCT)),
    }


@dataclass(frozen=True, eq=False)
class ValidationResult:
    """Output of :func:`validate`.

    Attributes
    ----------
    conditions
        One row per observation × parameter set: ``dataset``, ``params``, ``condition``, ``freq_hz``,
        ``a_rms_g``, ``a_mean_abs_g``, ``t_min``, ``observed_pct``, ``predicted_pct``, ``error_pct``
        (predicted − observed, percentage points).
    summary
        One row per dataset × parameter set: ``dataset``, ``params``, ``role`` (``"published"`` for a
        named set, ``"given"`` for another set, ``"fitted"`` on the dataset it was fitted on and
        ``"held-out"`` on the others), then :func:`score`'s columns.
    params
        The sets, in order.
    method, dt_s
        Integration method and step (s).
    """

    conditions: pd.DataFrame
    summary: pd.DataFrame
    params: tuple[SVCParams, ...]
    method: str
    dt_s: float
    user: tuple[UserData, ...] = ()
    survival: pd.DataFrame | None = None
    user_curves: pd.DataFrame | None = None

    def user_data(self, dataset: str) -> UserData | None:
        """The user data file of ``dataset``, or ``None`` for a bundled dataset."""
        return next((u for u in self.user if u.name == dataset), None)

    def kind(self, dataset: str) -> str:
        """``"end"``, ``"time_course"`` or ``"time_to_event"``."""
        u = self.user_data(dataset)
        return u.kind if u is not None else DATASETS[dataset].kind

    def title(self, dataset: str) -> str:
        """One-line title of a dataset (bundled or user)."""
        u = self.user_data(dataset)
        return u.title if u is not None else dataset_title(dataset)

    def records(self) -> list[dict[str, Any]]:
        """One plain-JSON record per dataset × set: the summary row and its ``conditions`` (list)."""
        out = []
        for row in self.summary.to_dict("records"):
            sel = self.conditions[
                (self.conditions["dataset"] == row["dataset"]) & (self.conditions["params"] == row["params"])
            ]
            cols = ["condition", "freq_hz", "a_rms_g", "a_mean_abs_g", "t_min", "observed_pct"]
            cols += [c for c in ("axis", "n") if c in sel.columns]
            conds = sel[[*cols, "predicted_pct", "error_pct"]].to_dict("records")
            rec: dict[str, Any] = {str(k): _plain(v) for k, v in row.items()}
            rec["conditions"] = [{str(k): _plain(v) for k, v in c.items()} for c in conds]
            if self.survival is not None:
                surv = self.survival[
                    (self.survival["dataset"] == row["dataset"]) & (self.survival["params"] == row["params"])
                ]
                if len(surv):
                    rec["survival"] = [
                        {str(k): _plain(v) for k, v in r.items()} for r in surv.to_dict("records")
                    ]
            out.append(rec)
        return out


def _plain(v: Any) -> Any:
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, float | np.floating):
        return float(v) if np.isfinite(v) else None
    if v is not None and not isinstance(v, str | int | bool):
        return str(v)
    return v


def _role(p: SVCParams, dataset: str, fitted_on: Mapping[str, str]) -> str:
    if p.name in fitted_on:
        return "fitted" if fitted_on[p.name] == dataset else "held-out"
    known = PARAMETER_SETS.get(p.name)
    return "published" if known is not None and known == p else "given"


def validate(
    params: ParamsLike | Sequence[ParamsLike] = MSI_PARAMETER_SETS,
    datasets: str | Iterable[str] | None = None,
    *,
    method: Literal["rk4", "euler"] = "rk4",
    dt_s: float = 0.01,
    n_jobs: int = -1,
    fitted_on: Mapping[str, str] | None = None,
    user_data: Sequence[UserData] = (),
) -> ValidationResult:
    """Run parameter set(s) on the published conditions (one batch) and compare with the observations.

    Parameters
    ----------
    params
        One set or several (names, :class:`~msdata.svc.SVCParams`, mappings); default the three
        published sets. Names must be distinct.
    datasets
        Names of :data:`~msdata.svc.human_data.DATASETS` (default all three, or none when ``user_data``
        is given).
    method, dt_s, n_jobs
        ``"rk4"`` (default) or ``"euler"`` (the author's scheme: 0.2 Hz / 0.234 g with ``inoue2023`` gives
        the published 70.989271 % at dt 0.01 s); integration step, s; threads, -1 = all cores.
    fitted_on
        Set name → the dataset it was fitted on (marks ``role`` "fitted" / "held-out").
    user_data
        Users' data files (:func:`~msdata.svc.user_data.read_user_data`), each a dataset named by its
        file stem, compared by :func:`~msdata.svc.user_compare.compare_user_data` (for time-to-event
        files also the Kaplan–Meier table ``survival``).

    Returns
    -------
    ValidationResult
        Tidy tables ``conditions`` (per observation) and ``summary`` (per dataset × set).

    Raises
    ------
    ParameterError
        Unknown set or dataset, duplicate set names, invalid method, step or n_jobs.
    """
    import pandas as pd

    sets = _distinct_sets(params)
    users = _check_user_names(user_data)
    frames: list[pd.DataFrame] = []
    used_dt = check_step(dt_s)
    if datasets is not None or not users:
        frames, used_dt = _published_rows(sets, datasets, method, dt_s, n_jobs)
    compared = [compare_user_data(u, sets, method=method, dt_s=dt_s, n_jobs=n_jobs) for u in users]
    conditions = pd.concat([*frames, *(c.conditions for c in compared)], ignore_index=True)
    return ValidationResult(
        conditions=conditions,
        summary=_summary(conditions, sets, dict(fitted_on or {})),
        params=tuple(sets),
        method=method,
        dt_s=used_dt,
        user=tuple(users),
        survival=_concat([c.survival for c in compared if c.survival is not None]),
        user_curves=_concat([c.curves for c in compared]),
    )


def _distinct_sets(params: ParamsLike | Sequence[ParamsLike]) -> list[SVCParams]:
    from msdata.errors import ParameterError, describe

    sets = resolve_param_sets(params)
    names = [p.name for p in sets]
    if len(set(names)) != len(names):
        raise ParameterError(
            describe(
                "parameter sets with the same name",
                field="params",
                expected="distinct names (rename with SVCParams.replace(name=...))",
                found=repr(names),
            )
        )
    return sets


def _summary(conditions: pd.DataFrame, sets: list[SVCParams], fitted_on: dict[str, str]) -> pd.DataFrame:
    """One row per dataset × set: its role and :func:`score` of its observations."""
    import pandas as pd

    summary_rows = []
    for ds in dict.fromkeys(conditions["dataset"]):
        for p in sets:
            sel = conditions[(conditions["dataset"] == ds) & (conditions["params"] == p.name)]
            summary_rows.append(
                {"dataset": ds, "params": p.name, "role": _role(p, ds, fitted_on)}
                | score(sel["observed_pct"], sel["predicted_pct"])
            )
    return pd.DataFrame(summary_rows)


def _published_rows(
    sets: list[SVCParams],
    datasets: str | Iterable[str] | None,
    method: Literal["rk4", "euler"],
    dt_s: float,
    n_jobs: int,
) -> tuple[list[pd.DataFrame], float]:
    """Per set the observations of the bundled datasets with the predictions; the step used."""
    stim, obs = published_stimuli(datasets, dt_s=dt_s)
    pred = predict_incidence(stim, sets, method=method, n_jobs=n_jobs)
    frames = []
    for p, row in zip(sets, pred, strict=True):
        tab = obs.copy()
        tab.insert(1, "params", p.name)
        tab["predicted_pct"] = row
        tab["error_pct"] = row - tab["observed_pct"].to_numpy()
        frames.append(tab)
    return frames, stim.dt_s


def _concat(frames: list[pd.DataFrame]) -> pd.DataFrame | None:
    import pandas as pd

    return pd.concat(frames, ignore_index=True) if frames else None


def _check_user_names(user_data: Sequence[UserData]) -> list[UserData]:
    """The user datasets, refused when a name repeats or is a bundled dataset's."""
    from msdata.errors import ParameterError, describe

    users = list(user_data)
    names = [u.name for u in users]
    clash = sorted({n for n in names if names.count(n) > 1 or n in DATASETS})
    if clash:
        raise ParameterError(
            describe(
                "user datasets with the same name",
                field="data",
                expected="file stems distinct from each other and from the bundled datasets "
                + ", ".join(DATASETS),
                found=", ".join(repr(c) for c in clash),
                fix="rename the file",
            )
        )
    return users


def frequency_curves(
    params: ParamsLike | Sequence[ParamsLike],
    a_rms_g: ArrayLike,
    freq_hz: ArrayLike,
    *,
    method: Literal["rk4", "euler"] = "rk4",
    dt_s: float = 0.01,
    duration_s: float = DURATION_S,
    n_jobs: int = -1,
    chunk: int = 8,
) -> pd.DataFrame:
    """The model's incidence after ``duration_s`` on a frequency × acceleration grid (figure lines).

    Vertical sinusoids with ω = 0 are pure translation, for which the model is linear from its rest
    state: the conflict of amplitude a is a/a₀ times that of amplitude a₀. So each frequency is
    simulated once (at the largest level) and every level follows from its stored stage conflicts
    scaled by (a/a₀)² — exact up to rounding (checked against direct runs in the tests).

    Parameters
    ----------
    params
        Set(s).
    a_rms_g
        Acceleration levels, RMS, g.
    freq_hz
        Frequencies, Hz.
    method, dt_s, duration_s, n_jobs
        As :func:`validate`; duration in s.
    chunk
        Frequencies simulated at once (memory: 4 floats per sample per frequency with ``rk4``).

    Returns
    -------
    pandas.DataFrame
        ``params``, ``a_rms_g``, ``freq_hz``, ``predicted_pct``.
    """
    import pandas as pd

    levels = np.atleast_1d(np.asarray(a_rms_g, dtype=np.float64))
    freqs = np.atleast_1d(np.asarray(freq_hz, dtype=np.float64))
    a0 = float(levels.max())
    rows: list[dict[str, Any]] = []
    for p in resolve_param_sets(params):
        lag = [[p.b_m_s2, p.tau_I_s, p.P_pct]]
        for start in range(0, freqs.size, max(1, chunk)):
            fr = freqs[start : start + max(1, chunk)]
            stim = vertical_sine_stimuli(fr, np.full(fr.size, a0), duration_s=duration_s, dt_s=dt_s)
            stages = compute_conflict_stages(stim, p, method=method, n_jobs=n_jobs)
            for a in levels:
                msi = stages.incidence(lag, n_jobs=n_jobs, scale2=np.full(fr.size, (a / a0) ** 2))[0]
                rows.extend(
                    {"params": p.name, "a_rms_g": float(a), "freq_hz": float(f), "predicted_pct": float(v)}
                    for f, v in zip(fr, msi, strict=True)
                )
            del stages
    return pd.DataFrame(rows)


def time_course_curves(
    params: ParamsLike | Sequence[ParamsLike],
    freq_hz: ArrayLike,
    a_rms_g: ArrayLike,
    *,
    step_min: float = 1.0,
    method: Literal["rk4", "euler"] = "rk4",
    dt_s: float = 0.01,
    duration_s: float = DURATION_S,
    n_jobs: int = -1,
) -> pd.DataFrame:
    """The model's incidence over time (every ``step_min`` minutes) for the given conditions.

    Returns
    -------
    pandas.DataFrame
        ``params``, ``freq_hz``, ``a_rms_g``, ``t_min``, ``predicted_pct``.
    """
    import pandas as pd

    fr = np.atleast_1d(np.asarray(freq_hz, dtype=np.float64))
    ar = np.atleast_1d(np.asarray(a_rms_g, dtype=np.float64))
    t_min = np.arange(0.0, duration_s / 60.0 + 1e-9, step_min)
    stim = vertical_sine_stimuli(fr, ar, [t_min * 60.0] * fr.size, duration_s=duration_s, dt_s=dt_s)
    sets = resolve_param_sets(params)
    pred = predict_incidence(stim, sets, method=method, n_jobs=n_jobs)
    cond = stim.obs_condition
    tt = stim.obs_time_s / 60.0
    frames = [
        pd.DataFrame(
            {"params": p.name, "freq_hz": fr[cond], "a_rms_g": ar[cond], "t_min": tt, "predicted_pct": row}
        )
        for p, row in zip(sets, pred, strict=True)
    ]
    return pd.concat(frames, ignore_index=True)


def dataset_title(name: str) -> str:
    """One-line title of a dataset (for tables and figures)."""
    return DATASETS[check_datasets(name)[0]].title


HUMAN_DATA_CITATION = "McCauley et al. 1976, 2-h incidence"
"""The short citation of :data:`DEFAULT_FIT_DATASET` in :meth:`HumanDataError.text`."""


@dataclass(frozen=True)
class HumanDataError:
    """How far one MSI parameter set is from the people of the 1976 2-h grid (:func:`human_data_error`).

    Attributes
    ----------
    params
        The set's name.
    dataset
        ``"mccauley1976_2h"`` (:data:`DEFAULT_FIT_DATASET`).
    citation
        ``"McCauley et al. 1976, 2-h incidence"``; ``source`` the full publication.
    rmse_pct
        √mean((predicted − observed)²) over the conditions, percentage points (incidence, %).
    mean_bias_pct
        mean(predicted − observed), percentage points (< 0: the set under-predicts).
    n_conditions
        Conditions compared (25).
    method, dt_s
        Integration method and step, s.
    """

    params: str
    dataset: str
    citation: str
    source: str
    rmse_pct: float
    mean_bias_pct: float
    n_conditions: int
    method: str
    dt_s: float

    def text(self) -> str:
        """One line: ``"wada2018: RMSE 31.0 points, mean bias −24.1 points against McCauley et al. 1976,
        2-h incidence, n = 25"``."""
        bias = f"{self.mean_bias_pct:+.1f}".replace("-", "\u2212")
        return (
            f"{self.params}: RMSE {self.rmse_pct:.1f} points, mean bias {bias} points against "
            f"{self.citation}, n = {self.n_conditions}"
        )


def human_data_error_text(name: str) -> str:
    """One line on how far the MSI set ``name`` is from human data, for the tables and reports that show
    its MSI: :meth:`HumanDataError.text` of a bundled set with its published values; for any other set
    a pointer to ``msdata validate`` (the 2-h simulation of 25 conditions is not run behind a report).

    >>> human_data_error_text("wada2018")
    'wada2018: RMSE 31.0 points, mean bias −24.1 points against McCauley et al. 1976, 2-h incidence, n = 25'
    """
    from msdata.svc.params import PARAMETER_SETS

    known = BUNDLED_SET_ERRORS.get(name)
    if known is None or name not in PARAMETER_SETS:
        return f"{name}: not validated against human data here (run `msdata validate --params {name}`)"
    ds = DATASETS[DEFAULT_FIT_DATASET]
    rmse, bias, n = known
    return HumanDataError(name, ds.name, HUMAN_DATA_CITATION, ds.source, rmse, bias, n, "rk4", 0.01).text()


def human_data_error(
    params: ParamsLike = "wada2018", *, method: Literal["rk4", "euler"] = "rk4", dt_s: float = 0.01
) -> HumanDataError:
    """The RMSE and the mean bias of an MSI set on the 1976 2-h grid: the ``rmse_pct`` and
    ``mean_error_pct`` that ``msdata validate`` (:func:`validate`, same method and step) reports for
    ``mccauley1976_2h``.

    Memoised per parameter values, method and step (not the name: a renamed copy costs nothing): the
    first call simulates the 25 conditions for 2 h (seconds, :func:`validate`), later calls return at
    once, so reports may call it for every set they show.

    Parameters
    ----------
    params
        A name, :class:`~msdata.svc.SVCParams` or mapping (an MSI set; a MISC set is refused).
    method, dt_s
        As :func:`validate` (default ``"rk4"``, 0.01 s: those of ``msdata validate``).

    Raises
    ------
    ParameterError
        Unknown or invalid set, a MISC set, invalid method or step.
    """
    p = get_msi_params(params)
    values = tuple(getattr(p, f.name) for f in dataclasses.fields(p) if f.name != "name")
    rmse, bias, n, used_dt = _grid_error(values, method, float(dt_s))
    ds = DATASETS[DEFAULT_FIT_DATASET]
    return HumanDataError(p.name, ds.name, HUMAN_DATA_CITATION, ds.source, rmse, bias, n, method, used_dt)


@functools.lru_cache(maxsize=64)
def _grid_error(
    values: tuple[float, ...], method: Literal["rk4", "euler"], dt_s: float
) -> tuple[float, float, int, float]:
    """(RMSE, mean error, n, step) of the set with these field values on the 1976 2-h grid."""
    names = [f.name for f in dataclasses.fields(SVCParams) if f.name != "name"]
    fields: dict[str, Any] = dict(zip(names, values, strict=True))
    p = SVCParams(**fields)
    res = validate(p, DEFAULT_FIT_DATASET, method=method, dt_s=dt_s)
    row = res.summary.iloc[0]
    return float(row["rmse_pct"]), float(row["mean_error_pct"]), int(row["n_observations"]), res.dt_s
