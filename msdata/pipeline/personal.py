"""Personal MISC models: a participant's MISC ratings over their drives → that person's fitted parameters.

After the drives are analysed, :func:`fit_personal_model` fits chosen parameters of a MISC set (default
b, K, β₁, β₂, as Inoue, Dang, Liu et al. 2025 do per participant) to one participant's ratings over one
or more drives with :func:`msdata.svc.fit`. Each drive enters with the pipeline's boundaries: its
head-frame input exactly as fed to the model (the drive signals' motion rows: ω, f, gravity in head
axes, from the drive's first still sample), then the rest; ratings may fall in the rest after the drive,
where MISC keeps developing. Every drive is one condition of the fit, so its leave-one-out is
leave-one-drive-out: each drive's ratings predicted by a fit to the others.

:func:`fit_personal_models` does it for every participant (or participant × role) of a session and
returns the per-participant parameter table (:func:`msdata.schema.misc_fit_columns`), the ratings with
the personal model's prediction (``misc_personal``, ``misc_personal_loo``) and the personal MISC time
course of every drive. :func:`predict_misc` is the prediction of a set (e.g. a fitted one) for any
analysed drive.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from msdata.errors import Finding, MsdataError, ParameterError, describe
from msdata.findings import Code
from msdata.pipeline.options import resolve_options
from msdata.schema import (
    CI_OPEN,
    HEAD_INPUT_COLUMNS,
    LOO_RMSE_MISC,
    MISC_PERSONAL,
    MISC_PERSONAL_LOO,
    MISC_RATING,
    N_DRIVES,
    N_RATINGS,
    RMSE_MISC,
    T_DRIVE_S,
    T_RUN_S,
    misc_fit_columns,
)

if TYPE_CHECKING:
    import pandas as pd

    from msdata.pipeline.drive import DriveResult
    from msdata.session import Session
    from msdata.svc import Exposure, FitResult, ModelParams
    from msdata.svc.exposures import ExposureStimuli

__all__ = [
    "COURSE_STEP_S",
    "PersonalFit",
    "PersonalModels",
    "assemble_personal_models",
    "drive_exposure",
    "fit_group",
    "fit_personal_model",
    "fit_personal_models",
    "personal_groups",
    "personal_start",
    "predict_misc",
]

COURSE_STEP_S = 1.0
"""Step of the personal MISC time courses (``misc_courses``), s."""

_USABLE = ("motion", "rest")


@dataclass
class PersonalFit:
    """One personal model (:func:`fit_personal_model`).

    Attributes
    ----------
    participant, role
        Whose model, and fitted to which role's drives (``"all"``: every drive of the participant).
    drives
        The drives whose ratings it was fitted to, in the order of the fit's conditions.
    result
        The fit (:class:`msdata.svc.FitResult`): the fitted set, 95 % profile intervals, RMSE and the
        leave-one-drive-out RMSE, in MISC points.
    ratings
        The ratings used (rows of the drives' ratings tables), with ``misc_personal`` (the fitted model
        at each rating) and ``misc_personal_loo`` (the fit without that rating's drive; NaN with one
        drive).
    """

    participant: str
    role: str
    drives: tuple[str, ...]
    result: FitResult
    ratings: pd.DataFrame


@dataclass
class PersonalModels:
    """Every personal model of a session (:func:`fit_personal_models`).

    Attributes
    ----------
    table
        One row per fit (:func:`msdata.schema.misc_fit_columns`).
    ratings
        Every rating of the session, with ``misc_personal`` and ``misc_personal_loo`` (NaN where no
        personal model was fitted).
    courses
        The personal model's MISC time course per drive × role of a fitted participant: ``session``,
        ``drive``, ``role``, ``participant``, ``t_s`` (vehicle timeline), ``t_drive_s``, ``phase``
        (``"motion"`` / ``"rest"``), ``misc_personal``, every :data:`COURSE_STEP_S`.
    fits
        The fits themselves.
    findings
        Fits that could not be made (too few ratings, no usable drive) or did not converge.
    """

    table: pd.DataFrame
    ratings: pd.DataFrame
    courses: pd.DataFrame
    fits: list[PersonalFit] = field(default_factory=list)
    findings: list[Finding] = field(default_factory=list)


def drive_exposure(result: DriveResult, role: str) -> dict[str, Any]:
    """A drive × role's model input as the drive model saw it: ``t`` (s from the drive's start), ``omega``
    (rad/s), ``f`` (m/s²), ``g0`` and ``rest_f`` (gravity in head axes at the first and the last sample,
    m/s²; head axes x fwd, y left, z up) and ``start_s`` (the start on the vehicle timeline), from
    ``result.drive_signals[role]``.

    Raises
    ------
    ParameterError
        The drive has no model input for that role (no head data, or too little).
    """
    sig = result.drive_signals.get(role)
    if sig is None or not len(sig):
        raise ParameterError(
            describe(
                "no drive model input for this role",
                field="role",
                expected=f"a role with drive signals in drive {result.drive!r} "
                f"({', '.join(sorted(result.drive_signals)) or 'none'})",
                found=repr(role),
                fix="see the drive's findings (head coverage)",
            )
        )
    m = sig[sig["phase"] == "motion"]
    g = m[list(HEAD_INPUT_COLUMNS["g"])].to_numpy(dtype=np.float64)
    return {
        "t": m[T_RUN_S].to_numpy(dtype=np.float64),
        "omega": m[list(HEAD_INPUT_COLUMNS["omega"])].to_numpy(dtype=np.float64),
        "f": m[list(HEAD_INPUT_COLUMNS["f"])].to_numpy(dtype=np.float64),
        "g0": g[0],
        "rest_f": g[-1],
        "start_s": float(m["t_s"].iloc[0]),
    }


def predict_misc(
    result: DriveResult,
    role: str,
    params: str | ModelParams | Mapping[str, Any] = "inoue2025_misc",
    *,
    rest_s: float = 1500.0,
) -> Exposure:
    """The MISC a set (a published one, or a fitted personal set) predicts for an analysed drive: the
    drive model's exposure (its input from the first still sample, then ``rest_s`` of rest, in the fits'
    fixed RK4 rest steps, ``rest_scheme="fixed"``, so that it gives the fit's own predictions; the drive
    model's adaptive rest agrees to a few 1e-8).

    The exposure's times are seconds from the drive's start (``drive_exposure(result, role)["start_s"]``
    on the vehicle timeline); ``.at(times)`` reads it at ratings' ``t_drive_s``.
    """
    from msdata.svc import simulate_exposure  # lazy: msdata.svc (start-up)

    x = drive_exposure(result, role)
    return simulate_exposure(
        x["t"], x["omega"], x["f"], g0=x["g0"], rest_f=x["rest_f"], params=params, rest_s=rest_s,
        rest_scheme="fixed",
    )  # fmt: skip


def _usable_ratings(
    results: Sequence[DriveResult], participant: str, role: str | None
) -> list[tuple[DriveResult, str, pd.DataFrame]]:
    out = []
    for res in results:
        r = res.ratings
        if not len(r):
            continue
        mine = r[(r["participant"] == participant) & r["phase"].isin(_USABLE)]
        if role is not None:
            mine = mine[mine["role"] == role]
        for rl in sorted(set(mine["role"])):
            part = mine[mine["role"] == rl]
            if len(part) and rl in res.drive_signals:
                out.append((res, str(rl), part))
    return out


def _stimuli(groups: list[tuple[DriveResult, str, pd.DataFrame]], rest_s: float) -> ExposureStimuli:
    from msdata.svc.exposures import make_exposure_stimuli  # lazy: msdata.svc (start-up)

    xs = [drive_exposure(res, rl) for res, rl, _ in groups]
    return make_exposure_stimuli(
        [x["t"] for x in xs], [x["omega"] for x in xs], [x["f"] for x in xs],
        g0=[x["g0"] for x in xs], rest_f=[x["rest_f"] for x in xs],
        obs_times_s=[part[T_DRIVE_S].to_numpy(dtype=np.float64) for _, _, part in groups], rest_s=rest_s,
        labels=[f"{res.drive}:{rl}" for res, rl, _ in groups],
    )  # fmt: skip


def fit_personal_model(
    results: Sequence[DriveResult],
    participant: str,
    *,
    role: str | None = None,
    params: str | ModelParams | Mapping[str, Any] = "inoue2025_misc",
    free: Sequence[str] | None = None,
    bounds: Mapping[str, tuple[float, float]] | None = None,
    rest_s: float = 1500.0,
    ci: bool | Literal["later"] = True,
    loo: bool = True,
) -> PersonalFit:
    """Fit a participant's personal MISC model to their ratings over analysed drives.

    Parameters
    ----------
    results
        Analysed drives (:func:`msdata.pipeline.analyse_drive`); those where ``participant`` has usable
        ratings (phase ``"motion"`` or ``"rest"``) take part, each drive × role one condition.
    participant
        Whose ratings.
    role
        Only the drives where the participant had this role (``"driver"`` / ``"passenger"``); ``None``:
        every drive.
    params
        MISC set to start from (its other fields stay fixed).
    free, bounds
        Free parameters (default b, K, β₁, β₂) and their bounds, as :func:`msdata.svc.fit`.
    rest_s
        The rest after each drive, s (the drive model's ``msi_rest_s``).
    ci, loo
        95 % profile intervals (``"later"``: pending, as :func:`msdata.svc.fit` says); leave-one-drive-out
        re-fits.

    Returns
    -------
    PersonalFit

    Raises
    ------
    ParameterError
        No drive with usable ratings of the participant (in that role), or what :func:`msdata.svc.fit`
        raises (too few ratings, bad bounds, a non-MISC set).
    """
    start = _misc_start(params)
    groups = _rated_groups(results, participant, role)
    stim = _stimuli(groups, rest_s)
    res, used = _fit_ratings(stim, groups, start, free=free, bounds=bounds, ci=ci, loo=loo)
    return PersonalFit(
        participant=participant,
        role=role or "all",
        drives=tuple(g[0].drive for g in groups),
        result=res,
        ratings=used,
    )


def _fit_ratings(
    stim: ExposureStimuli,
    groups: list[tuple[DriveResult, str, pd.DataFrame]],
    start: ModelParams,
    *,
    free: Sequence[str] | None,
    bounds: Mapping[str, tuple[float, float]] | None,
    ci: bool | Literal["later"],
    loo: bool,
) -> tuple[FitResult, pd.DataFrame]:
    """The fit to the groups' ratings (:func:`msdata.svc.fit`) and those ratings with the personal
    model's MISC and its leave-one-drive-out prediction."""
    import pandas as pd

    from msdata.svc import fit  # lazy: msdata.svc (start-up)

    used = pd.concat([part for _, _, part in groups], ignore_index=True)
    y = used[MISC_RATING].to_numpy(dtype=np.float64)
    res = fit(stim, y, params=start, free=free, bounds=bounds, ci=ci, loo=loo)
    used[MISC_PERSONAL] = res.predicted
    used[MISC_PERSONAL_LOO] = y + res.loo_residuals if res.loo_residuals is not None else math.nan
    return res, used


def _misc_start(params: str | ModelParams | Mapping[str, Any]) -> ModelParams:
    """The parameter set a personal model starts from; :class:`ParameterError` unless it predicts MISC."""
    from msdata.svc import get_params  # lazy: msdata.svc (start-up)

    start = get_params(params)
    if start.quantity != "misc":
        raise ParameterError(
            describe(
                "a personal model needs a MISC parameter set",
                field="params",
                expected="a set predicting MISC, such as 'inoue2025_misc'",
                found=f"{start.name!r}, which predicts {start.quantity!r}",
            )
        )
    return start


def _rated_groups(
    results: Sequence[DriveResult], participant: str, role: str | None
) -> list[tuple[DriveResult, str, pd.DataFrame]]:
    """The drive × role groups with usable ratings of ``participant`` (:class:`ParameterError` if none)."""
    groups = _usable_ratings(results, participant, role)
    if not groups:
        raise ParameterError(
            describe(
                "no usable ratings for a personal model",
                field="participant",
                expected="ratings (during a drive or its rest) of this participant"
                + (f" as {role}" if role else "")
                + " in drives with a drive model",
                found=repr(participant),
            )
        )
    return groups


def _row(session: str, pf: PersonalFit) -> dict[str, Any]:
    from msdata.svc import MISC_PARAMETER_FIELDS  # lazy: msdata.svc (start-up)

    r = pf.result
    row: dict[str, Any] = {
        "session": session,
        "participant": pf.participant,
        "role": pf.role,
        "condition": "all",
        "drives": ",".join(dict.fromkeys(pf.drives)),
        N_DRIVES: len(set(pf.drives)),
        N_RATINGS: int(r.observed.size),
        "params": r.initial.name,
        "free": ",".join(r.free),
        "success": bool(r.success),
        RMSE_MISC: r.rmse,
        LOO_RMSE_MISC: math.nan if r.loo_rmse is None else r.loo_rmse,
    }
    for f in MISC_PARAMETER_FIELDS:
        row[f] = float(getattr(r.params, f))
        lo, hi = r.ci.get(f, (math.nan, math.nan))
        row[f"{f}_ci_low"], row[f"{f}_ci_high"] = lo, hi
    row[CI_OPEN] = ",".join(
        f"{f}:{end}"
        for f in r.free
        for end, is_open in zip(("low", "high"), r.ci_open[f], strict=True)
        if is_open
    )
    return row


def _course(
    session: str, res: DriveResult, role: str, pf: PersonalFit, rest_s: float, until_s: float
) -> pd.DataFrame:
    """The personal model's MISC over a drive × role, every COURSE_STEP_S, through the rest up to
    ``until_s`` after the drive's start."""
    import pandas as pd

    x = drive_exposure(res, role)
    e = predict_misc(res, role, pf.result.params, rest_s=rest_s)
    every = max(1, round(COURSE_STEP_S / float(x["t"][1] - x["t"][0])))
    t_m, y_m = e.t[::every], e.output[::every]
    keep = e.t_rest <= until_s
    step = max(1, round(COURSE_STEP_S / e.rest_dt_s))
    t_r, y_r = e.t_rest[keep][step - 1 :: step], e.output_rest[keep][step - 1 :: step]
    t = np.concatenate([t_m, t_r])
    return pd.DataFrame(
        {
            "session": session,
            "drive": res.drive,
            "role": role,
            "participant": pf.participant,
            "t_s": t + x["start_s"],
            T_DRIVE_S: t,
            "phase": ["motion"] * t_m.size + ["rest"] * t_r.size,
            MISC_PERSONAL: np.concatenate([y_m, y_r]),
        }
    )


def personal_groups(session: Session, results: Sequence[DriveResult]) -> list[tuple[str, str | None]]:
    """The groups of the session's personal models that ``results`` have ratings for: ``(participant,
    None)``, or ``(participant, role)`` with ``fit_misc_by = "role"``, sorted."""
    people: set[str] = set()
    for res in results:
        if len(res.ratings):
            people.update(str(p) for p in res.ratings["participant"])
    if session.analysis.fit_misc_by == "participant":
        return [(p, None) for p in sorted(people)]
    out: list[tuple[str, str | None]] = []
    for p in sorted(people):
        roles = {
            str(rl)
            for res in results
            if len(res.ratings)
            for rl in res.ratings.loc[res.ratings["participant"] == p, "role"]
        }
        out.extend((p, rl) for rl in ("driver", "passenger") if rl in roles)
    return out


GroupFit = tuple["PersonalFit | MsdataError", list["pd.DataFrame"]]
"""One group's model (or why it has none) and its time courses (:func:`fit_group`)."""


def fit_group(
    session: Session,
    results: Sequence[DriveResult],
    group: tuple[str, str | None],
    start: str,
    ci: bool | Literal["later"] = True,
) -> GroupFit:
    """One group's personal model as the session's ``[analysis]`` asks, and its time course over every
    drive × role it was fitted to; an independent task (``results``: at least every drive the
    participant has ratings in, in the session's order; ``ci="later"``: the intervals pending, as
    :func:`fit_personal_model` says)."""
    a = session.analysis
    try:
        pf = fit_personal_model(
            results, group[0], role=group[1], params=start, free=list(a.fit_misc_free),
            bounds=dict(a.fit_misc_bounds) or None, rest_s=a.msi_rest_s, ci=ci,
        )  # fmt: skip
    except MsdataError as err:
        return err, []
    return pf, _courses_of(session, results, pf)


def _fit_all(
    session: Session,
    results: Sequence[DriveResult],
    groups: list[tuple[str, str | None]],
    start: str,
    threads: int,
) -> list[GroupFit]:
    """Every group's personal model (or why not), on ``threads`` threads: the fits are independent and
    spend most of their time in kernels that release the GIL."""
    with ThreadPoolExecutor(max(1, min(len(groups), threads))) as ex:
        return list(ex.map(lambda g: fit_group(session, results, g, start), groups))


def _gather_fits(
    session: Session,
    groups: list[tuple[str, str | None]],
    done: Sequence[GroupFit],
    findings: list[Finding],
) -> tuple[list[dict[str, Any]], list[PersonalFit], list[pd.DataFrame]]:
    """The table rows, fits and time courses of the groups' models ``done``; appends to ``findings``
    why a group has none (``misc_fit_skipped``) or did not converge (``misc_fit_not_converged``)."""
    rows, fits, courses = [], [], []
    for (pid, role), (pf, mine) in zip(groups, done, strict=True):
        who = f"participant {pid}" + (f" as {role}" if role else "")
        if isinstance(pf, MsdataError):
            findings.append(
                Code.MISC_FIT_SKIPPED.finding(f"{who}: no personal MISC model: {pf}", source="misc_fit")
            )
            continue
        if not pf.result.success:
            msg = f"{who}: the personal MISC fit did not converge ({pf.result.message})"
            findings.append(Code.MISC_FIT_NOT_CONVERGED.finding(msg, source="misc_fit"))
        fits.append(pf)
        rows.append(_row(session.name, pf))
        courses.extend(mine)
    return rows, fits, courses


def _courses_of(session: Session, results: Sequence[DriveResult], pf: PersonalFit) -> list[pd.DataFrame]:
    """The personal model's time course over every drive × role it was fitted to."""
    out = []
    for res in results:
        if res.drive not in pf.drives:
            continue
        for rl in [pf.role] if pf.role != "all" else list(res.drive_signals):
            mine = res.ratings[(res.ratings["participant"] == pf.participant) & (res.ratings["role"] == rl)]
            if rl in res.drive_signals and len(mine):
                until = float(np.nanmax(mine[T_DRIVE_S].to_numpy(dtype=np.float64)))
                out.append(_course(session.name, res, rl, pf, session.analysis.msi_rest_s, until))
    return out


def _with_personal(results: Sequence[DriveResult], fits: Sequence[PersonalFit]) -> pd.DataFrame:
    """Every rating of the session with ``misc_personal`` / ``misc_personal_loo`` (NaN where no model)."""
    import pandas as pd

    every = [r.ratings for r in results if len(r.ratings)]
    ratings = pd.concat(every, ignore_index=True) if every else pd.DataFrame()
    if not len(ratings):
        return ratings
    cols = [MISC_PERSONAL, MISC_PERSONAL_LOO]
    ratings[cols] = math.nan
    key = ["drive", "role", "participant", "line"]
    idx = ratings.set_index(key).index
    for pf in fits:
        upd = pf.ratings.set_index(key)[cols]
        hit = idx.isin(upd.index)
        ratings.loc[hit, cols] = upd.loc[idx[hit]].to_numpy()
    return ratings


def fit_personal_models(
    session: Session,
    results: Sequence[DriveResult],
    *,
    misc_params: Sequence[str] | None = None,
    threads: int | None = None,
) -> PersonalModels:
    """Every personal model of a session, as its ``[analysis]`` asks (``fit_misc_by``, ``fit_misc_free``,
    ``fit_misc_bounds``, ``msi_rest_s``).

    Parameters
    ----------
    session
        The session (its ``[analysis]``).
    results
        Its analysed drives.
    misc_params
        MISC sets; the fits start from the first (default: the session's resolved ``misc_params``).
    threads
        Fits run at once (default: one per core; the results do not depend on it).

    Returns
    -------
    PersonalModels
        A participant (or participant × role) whose model cannot be fitted (no usable ratings, too few
        for the free parameters) gets a ``misc_fit_skipped`` warning and no row; a fit that did not
        converge a ``misc_fit_not_converged`` warning. Nothing here raises for the data, so a batch
        goes on.
    """
    groups = personal_groups(session, results)
    start = personal_start(session, misc_params)
    done = _fit_all(session, results, groups, start, threads or os.cpu_count() or 1)
    return assemble_personal_models(session, results, groups, done)


def personal_start(session: Session, misc_params: Sequence[str] | None = None) -> str:
    """The MISC set the personal models start from: the first of ``misc_params`` (default: the
    session's resolved ``misc_params``), else ``inoue2025_misc``."""
    sets = list(misc_params) if misc_params is not None else list(resolve_options(session).misc_params)
    return sets[0] if sets else "inoue2025_misc"


def assemble_personal_models(
    session: Session,
    results: Sequence[DriveResult],
    groups: list[tuple[str, str | None]],
    done: Sequence[GroupFit],
) -> PersonalModels:
    """The session's personal models from every group's :func:`fit_group` (``groups``:
    :func:`personal_groups` of ``results``, ``done`` in the same order), as :func:`fit_personal_models`
    returns them."""
    import pandas as pd

    from msdata.svc import MISC_PARAMETER_FIELDS  # lazy: msdata.svc (start-up)

    findings: list[Finding] = []
    if not groups:
        msg = "fit_misc is on, but no analysed drive has ratings: no personal MISC model"
        findings.append(Code.MISC_FIT_SKIPPED.finding(msg, source="misc_fit"))
    rows, fits, courses = _gather_fits(session, groups, done, findings)
    table = pd.DataFrame(rows, columns=misc_fit_columns(MISC_PARAMETER_FIELDS))
    course_cols = ["session", "drive", "role", "participant", "t_s", T_DRIVE_S, "phase", MISC_PERSONAL]
    return PersonalModels(
        table=table.astype({N_DRIVES: "int64", N_RATINGS: "int64", "success": "bool"}),
        ratings=_with_personal(results, fits),
        courses=pd.concat(courses, ignore_index=True) if courses else pd.DataFrame([], columns=course_cols),
        fits=fits,
        findings=findings,
    )
