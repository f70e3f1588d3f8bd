"""The comparisons of the paper as one table: :func:`session_comparisons` builds it for any session,
:func:`paper_comparisons` is its configuration for the paper's design (strict: a comparison that cannot
run raises)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial
from itertools import combinations
from typing import Any, Literal

import numpy as np
import pandas as pd

from msdata.errors import DataQualityError, Finding, ParameterError, describe
from msdata.schema import (
    CORR_LAT_ACC_HEAD_ROLL,
    CORRELATION_BY_ROLE,
    EXPOSURE_MSI,
    FAMILIES,
    HEAD_ROLL_BY_CONDITION,
    HEAD_ROLL_BY_ROLE,
    MISC_FAMILIES,
    MSI_BY_PARAMS,
    MSI_BY_ROLE,
    RMS_HEAD_ROLL_DEG,
    RMS_HEAD_ROLL_DEMEANED_DEG,
    STATISTIC_MSI,
    STATISTIC_MSI_ALIASES,
    msi_params,
)
from msdata.stats._compare import (
    STATS_COLUMNS,
    adjust_holm,
    check_table,
    compare_conditions,
    compare_params,
    compare_roles,
    msi_column,
)
from msdata.stats._text import format_result

__all__ = ["HEAD_ROLL_COLUMNS", "fitted_parameters", "paper_comparisons", "session_comparisons"]

KNOWN_ORDER = ("mild", "hard")

HEAD_ROLL_COLUMNS = {"absolute": RMS_HEAD_ROLL_DEG, "demeaned": RMS_HEAD_ROLL_DEMEANED_DEG}
"""``head_roll_rms`` → the metrics column the head-roll comparisons use."""

MsiQuantity = Literal["drive_peak", "run_peak", "run_end", "end", "peak"]


@dataclass(frozen=True)
class _Planned:
    family: str
    label: str
    run: Callable[..., pd.DataFrame]


@dataclass(frozen=True)
class _Config:
    conditions: list[str]
    params: list[str]
    msi: str
    head_roll: str
    all_sets_by_role: bool
    on_missing: Literal["raise", "drop"]
    options: dict[str, Any]


def fitted_parameters(misc_fits: pd.DataFrame) -> list[str]:
    """The parameters fitted in a personal-model table (its ``free`` column, comma-separated) that have a
    value column, in order.

    >>> t = pd.DataFrame({"free": ["b_m_s2,K", "b_m_s2,beta2_s"], "b_m_s2": [1.0, 2.0], "K": 1.0,
    ...                   "beta2_s": 9.0})
    >>> fitted_parameters(t)
    ['b_m_s2', 'K', 'beta2_s']
    """
    out: list[str] = []
    for free in misc_fits.get("free", pd.Series([], dtype=object)):
        for name in str(free).split(","):
            if name and name not in out and name in misc_fits:
                out.append(name)
    return out


def _plan_misc(misc_fits: pd.DataFrame | None, cfg: _Config) -> list[_Planned]:
    """Every fitted MISC parameter, drivers against passengers (personal models fitted per role)."""
    if misc_fits is None or not len(misc_fits) or not {"driver", "passenger"} <= set(misc_fits["role"]):
        return []
    kw = {"on_missing": cfg.on_missing, **cfg.options}
    fam = MISC_FAMILIES[0]
    return [
        _Planned(fam, f"{fam} {name}", partial(compare_roles, misc_fits, name, "all", family=fam, **kw))
        for name in fitted_parameters(misc_fits)
    ]


def _conditions(table: pd.DataFrame) -> list[str]:
    present = [str(c) for c in pd.unique(table["condition"])]
    known = [c for c in KNOWN_ORDER if c in present]
    return known + [c for c in present if c not in known]


def _msi_table(metrics: pd.DataFrame, drives: pd.DataFrame | None, quantity: str) -> pd.DataFrame | None:
    """The table holding MSI ``quantity`` (drives for the drive quantities), ``None`` when absent."""
    q = {"end": "run_end", "peak": "run_peak", **STATISTIC_MSI_ALIASES}.get(quantity, quantity)
    if q not in STATISTIC_MSI:
        raise ParameterError(
            describe(
                "unknown MSI quantity",
                field="msi_quantity",
                expected=" / ".join(map(repr, STATISTIC_MSI)),
                found=repr(quantity),
            )
        )
    table = drives if q in EXPOSURE_MSI else metrics
    return table if table is not None and len(table) else None


def _plan(metrics: pd.DataFrame, msi_table: pd.DataFrame | None, cfg: _Config) -> list[_Planned]:
    """Every comparison, in table order: per condition the roles (head roll, correlation, MSI per set),
    then every pair of conditions, then every other parameter set against the first."""
    kw = {"on_missing": cfg.on_missing, **cfg.options}
    roll, q = cfg.head_roll, cfg.msi
    out: list[_Planned] = []
    for c in cfg.conditions:
        for family, value in ((HEAD_ROLL_BY_ROLE, roll), (CORRELATION_BY_ROLE, CORR_LAT_ACC_HEAD_ROLL)):
            out.append(
                _Planned(
                    family, f"{family} {c}", partial(compare_roles, metrics, value, c, family=family, **kw)
                )
            )
        if msi_table is not None:
            for p in cfg.params if cfg.all_sets_by_role else cfg.params[:1]:
                run = partial(compare_roles, msi_table, msi_column(p, q), c, family=MSI_BY_ROLE, **kw)  # type: ignore[arg-type]
                out.append(_Planned(MSI_BY_ROLE, f"{MSI_BY_ROLE} {p} {c}", run))
    for a, b in combinations(cfg.conditions, 2):
        run = partial(compare_conditions, metrics, roll, a, b, family=HEAD_ROLL_BY_CONDITION, **kw)
        out.append(_Planned(HEAD_ROLL_BY_CONDITION, f"{HEAD_ROLL_BY_CONDITION} {a} vs {b}", run))
    if msi_table is not None:
        for p in cfg.params[1:]:
            for c in cfg.conditions:
                run = partial(
                    compare_params,
                    msi_table,
                    p,
                    cfg.params[0],
                    role="driver",
                    condition=c,
                    msi=q,  # type: ignore[arg-type]
                    family=MSI_BY_PARAMS,
                    **cfg.options,
                )
                out.append(_Planned(MSI_BY_PARAMS, f"{MSI_BY_PARAMS} {p} vs {cfg.params[0]} {c}", run))
    return out


def _execute(plan: list[_Planned], *, strict: bool) -> tuple[list[pd.DataFrame], list[Finding]]:
    """Run every planned comparison; with ``strict`` an error propagates, else it becomes a
    ``comparison_skipped`` finding. The comparisons' own findings keep their severity."""
    rows: list[pd.DataFrame] = []
    findings: list[Finding] = []
    for item in plan:
        own: list[Finding] = []
        try:
            rows.append(item.run(findings=own))
        except (DataQualityError, ParameterError) as err:
            if strict:
                raise
            findings.append(
                Finding("warning", "comparison_skipped", f"{item.label}: {err}", source="statistics")
            )
        findings.extend(own)
    return rows, findings


def _finish(rows: list[pd.DataFrame], holm: bool, order: Sequence[str] | None = None) -> pd.DataFrame:
    if not rows:
        return pd.DataFrame(columns=[*STATS_COLUMNS, "text"])
    table = pd.concat(rows, ignore_index=True)[list(STATS_COLUMNS)]
    if order is not None:
        rank = {f: i for i, f in enumerate(order)}
        table = table.iloc[np.argsort([rank[f] for f in table["family"]], kind="stable")].reset_index(
            drop=True
        )
    if holm:
        table["p_holm"] = np.nan
        for _, idx in table.groupby("family", sort=False).groups.items():
            table.loc[idx, "p_holm"] = adjust_holm(table.loc[idx, "p"].to_numpy())
    table["text"] = [format_result(r) for _, r in table.iterrows()]
    return table


def session_comparisons(
    metrics: pd.DataFrame,
    drives: pd.DataFrame | None = None,
    *,
    msi_quantity: MsiQuantity = "drive_peak",
    head_roll_rms: Literal["absolute", "demeaned"] = "demeaned",
    conditions: Sequence[str] | None = None,
    params: Sequence[str] | None = None,
    holm: bool = False,
    how: Literal["mean", "median"] = "mean",
    misc_fits: pd.DataFrame | None = None,
    **options: Any,
) -> tuple[pd.DataFrame, list[Finding]]:
    """The paper's comparisons (§4.2) for whatever conditions and parameter sets a session has.

    Each comparison runs on its own: one that cannot run (too few non-zero differences, an absent
    condition) is left out and reported as a finding, so a run with incomplete data still gets every
    statistic that can be computed. Participants without both sides of a comparison are dropped from it
    with a finding, never silently; every finding keeps its severity (e.g. ``exact_and_normal_disagree``
    is a warning). Values are aggregated per participant × role × condition first (``how``: the mean over
    runs, or over drives for the drive MSI).

    Parameters
    ----------
    metrics
        The per-run table (one row per run × role).
    drives
        The per-drive table (one row per drive × role; needed for ``msi_quantity="drive_peak"``).
    msi_quantity
        The MSI compared (:data:`msdata.schema.STATISTIC_MSI`): ``"drive_peak"`` (default: the model over
        the whole drive, then rest; one value per participant × condition × role), ``"run_peak"`` or
        ``"run_end"`` (the model per run; mean over runs). The ``metric`` column names it.
    head_roll_rms
        ``"demeaned"`` (``rms_head_roll_demeaned_deg``, about the run mean) or ``"absolute"``
        (``rms_head_roll_deg``, about the declared zero). The ``metric`` column names it.
    conditions, params
        Restrict to these (default: all in the tables; params in column order, the first is the
        baseline of ``msi_by_params``).
    holm
        Add ``p_holm`` within each family.
    how
        ``"mean"`` or ``"median"``.
    misc_fits
        The personal MISC models (``misc_fits`` of ``msdata run``, :func:`msdata.schema.misc_fit_columns`).
        When they were fitted per participant × role (``fit_misc_by = "role"``), every fitted parameter is
        compared between the roles: family ``misc_fit_by_role`` (:data:`msdata.schema.MISC_FAMILIES`),
        driver − passenger, paired by participant, condition ``"all"``.
    **options
        Passed to :func:`msdata.stats.wilcoxon`.

    Families (:data:`msdata.schema.FAMILIES`): ``head_roll_by_role``, ``correlation_by_role``,
    ``msi_by_role`` (driver − passenger per condition, every parameter set); ``head_roll_by_condition``
    (every pair of conditions, all participant × role pairs); ``msi_by_params`` (drivers, every other
    parameter set − the first, per condition); and with role-wise personal models ``misc_fit_by_role``.

    Returns
    -------
    (pandas.DataFrame, list of Finding)
        The table (:data:`STATS_COLUMNS`, ``p_holm`` when asked, ``text``) and the findings.
    """
    if head_roll_rms not in HEAD_ROLL_COLUMNS:
        raise ParameterError(
            describe(
                "unknown head-roll RMS",
                field="head_roll_rms",
                expected="'absolute' or 'demeaned'",
                found=repr(head_roll_rms),
            )
        )
    if not len(metrics):
        return _finish([], holm), [
            Finding("error", "no_statistics", "no metrics rows: no statistics computed", source="statistics")
        ]
    msi_table = _msi_table(metrics, drives, msi_quantity)
    sets = msi_params(msi_table.columns) if msi_table is not None else []
    cfg = _Config(
        conditions=list(conditions) if conditions else _conditions(metrics),
        params=[p for p in (params or sets) if p in sets],
        msi=msi_quantity,
        head_roll=HEAD_ROLL_COLUMNS[head_roll_rms],
        all_sets_by_role=True,
        on_missing="drop",
        options={"how": how, **options},
    )
    rows, findings = _execute(_plan(metrics, msi_table, cfg) + _plan_misc(misc_fits, cfg), strict=False)
    if msi_table is None:
        msg = f"no table holds the MSI quantity {msi_quantity!r}: no MSI comparisons"
        findings.append(Finding("warning", "comparison_skipped", msg, source="statistics"))
    return _finish(rows, holm), findings


def paper_comparisons(
    metrics: pd.DataFrame,
    holm: bool = False,
    params: tuple[str, str] = ("wada2018", "wada2018_driver"),
    msi: Literal["end", "peak"] = "end",
    *,
    conditions: tuple[str, str] = ("mild", "hard"),
    how: Literal["mean", "median"] = "mean",
    on_missing: Literal["raise", "drop"] = "raise",
    **options: Any,
) -> pd.DataFrame:
    """The statistics table of the paper (§4.2): every comparison as one row, with the text.

    The configuration of :func:`session_comparisons` for the paper's design: two conditions, two
    parameter sets, the head roll about zero (``rms_head_roll_deg``), the run MSI, the role comparison
    for ``params[0]`` only, and strict: a comparison that cannot run raises. Rows in family order.

    Families (Holm's correction, when asked, is applied within each family):

    ============================ ======================================= ======= ===================
    family                       metric                                  x − y   pairs
    ============================ ======================================= ======= ===================
    ``head_roll_by_role``        ``rms_head_roll_deg``, per condition    driver  participant (n)
                                                                         − pass.
    ``correlation_by_role``      ``corr_lat_acc_head_roll``, per cond.   driver  participant
                                                                         − pass.
    ``msi_by_role``              ``msi_<msi>_pct__<params[0]>``, per c.  driver  participant
                                                                         − pass.
    ``head_roll_by_condition``   ``rms_head_roll_deg``                   c₀ − c₁ participant × role
    ``msi_by_params``            ``msi_<msi>_pct``, drivers, per cond.   p₁ − p₀ participant
    ============================ ======================================= ======= ===================

    The parameter comparison is ``params[1]`` (the driver gains) minus ``params[0]``, so that z < 0
    reads "the driver gains lower the MSI", the sign the paper prints (z = −2.201).

    Parameters
    ----------
    metrics
        Per-run metrics table (CONTRIBUTING.md); runs are averaged per participant × role ×
        condition (``how``).
    holm
        Add ``p_holm``: Holm-adjusted ``p`` (normal approximation) within each family.
    params
        (baseline, alternative) SVC parameter sets; ``params[0]`` is used for the role comparison.
    msi
        ``"end"`` or ``"peak"`` MSI columns.
    conditions
        The two conditions (per-condition families use both; ``head_roll_by_condition`` is
        ``conditions[0]`` − ``conditions[1]``).
    how, on_missing
        As in :func:`compare_roles`.
    **options
        Passed to :func:`msdata.stats.wilcoxon`.

    Returns
    -------
    pandas.DataFrame
        :data:`STATS_COLUMNS`, then ``p_holm`` (when ``holm``) and ``text``
        (:func:`format_result`, paper style).

    Raises
    ------
    ParameterError
        Missing metric columns (all of them are named at once) or invalid options.
    DataQualityError
        Unpaired participants (with ``on_missing="raise"``), absent conditions or roles, or a
        comparison with fewer than 2 non-zero differences (the message names the comparison).
    """
    if len(conditions) != 2 or len(params) != 2:
        raise ParameterError(
            describe(
                "paper_comparisons needs two conditions and two parameter sets",
                field="conditions/params",
                expected="tuples of length 2",
                found=f"conditions={conditions!r}, params={params!r}",
            )
        )
    needed = [RMS_HEAD_ROLL_DEG, CORR_LAT_ACC_HEAD_ROLL, *(msi_column(p, msi) for p in params)]
    check_table(metrics, needed)
    cfg = _Config(
        conditions=list(conditions),
        params=list(params),
        msi=msi,
        head_roll=RMS_HEAD_ROLL_DEG,
        all_sets_by_role=False,
        on_missing=on_missing,
        options={"how": how, **options},
    )
    rows, _ = _execute(_plan(metrics, metrics, cfg), strict=True)
    return _finish(rows, holm, order=FAMILIES)
