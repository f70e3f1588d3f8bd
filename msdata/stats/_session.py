"""Every comparison of the paper for an arbitrary session, robust to comparisons that cannot run."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from itertools import combinations
from typing import Any, Literal

import numpy as np
import pandas as pd

from msdata.errors import DataQualityError, Finding, ParameterError, describe
from msdata.stats._compare import (
    STATS_COLUMNS,
    adjust_holm,
    compare_conditions,
    compare_params,
    compare_roles,
    msi_column,
)
from msdata.stats._text import format_result

__all__ = ["HEAD_ROLL_COLUMNS", "fitted_parameters", "session_comparisons"]

KNOWN_ORDER = ("mild", "hard")

HEAD_ROLL_COLUMNS = {"absolute": "rms_head_roll_deg", "demeaned": "rms_head_roll_demeaned_deg"}
"""``head_roll_rms`` → the metrics column the head-roll comparisons use."""

MsiQuantity = Literal["drive_peak", "run_peak", "run_end"]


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


def _conditions(table: pd.DataFrame) -> list[str]:
    present = [str(c) for c in pd.unique(table["condition"])]
    known = [c for c in KNOWN_ORDER if c in present]
    return known + [c for c in present if c not in known]


def _msi_table(
    metrics: pd.DataFrame, drives: pd.DataFrame | None, quantity: str
) -> tuple[pd.DataFrame | None, list[str]]:
    """The table holding MSI ``quantity`` and its parameter sets."""
    from msdata.schema import STATISTIC_MSI, msi_params

    if quantity not in STATISTIC_MSI:
        raise ParameterError(
            describe(
                "unknown MSI quantity",
                field="msi_quantity",
                expected=" / ".join(map(repr, STATISTIC_MSI)),
                found=repr(quantity),
            )
        )
    table = drives if quantity.startswith("drive") else metrics
    if table is None or not len(table):
        return None, []
    return table, msi_params(table.columns, quantity)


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
    with a finding, never silently. Values are aggregated per participant × role × condition first
    (``how``: the mean over runs, or over drives for the drive MSI).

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
        When they were fitted per participant × role (``fit_misc_by = "role"``), every free parameter is
        compared between the roles (family ``misc_fit_by_role``, driver − passenger, paired by
        participant, condition ``"all"``).
    **options
        Passed to :func:`msdata.stats.wilcoxon`.

    Families: ``head_roll_by_role``, ``correlation_by_role``, ``msi_by_role`` (driver − passenger per
    condition, every parameter set); ``head_roll_by_condition`` (every pair of conditions, all
    participant × role pairs); ``msi_by_params`` (drivers, every other parameter set − the first, per
    condition).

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
    empty = pd.DataFrame(columns=[*STATS_COLUMNS, "text"])
    if not len(metrics):
        return empty, [
            Finding("error", "no_statistics", "no metrics rows: no statistics computed", source="statistics")
        ]
    msi_table, msi_sets = _msi_table(metrics, drives, msi_quantity)
    conds = list(conditions) if conditions else _conditions(metrics)
    pars = [p for p in (params or msi_sets) if p in msi_sets]
    findings: list[Finding] = []
    rows: list[pd.DataFrame] = []
    kw: dict[str, Any] = {"how": how, **options}

    def attempt(label: str, fn: Callable[..., pd.DataFrame], *args: Any, **kwargs: Any) -> None:
        try:
            res = fn(*args, **kwargs)
        except (DataQualityError, ParameterError) as err:
            findings.append(Finding("warning", "comparison_skipped", f"{label}: {err}", source="statistics"))
            return
        for msg in res.get("findings", pd.Series([], dtype=object)):
            if isinstance(msg, str) and msg:
                findings.append(Finding("info", "comparison_note", f"{label}: {msg}", source="statistics"))
        rows.append(res)

    roll = HEAD_ROLL_COLUMNS[head_roll_rms]
    for c in conds:
        for family, value in (("head_roll_by_role", roll), ("correlation_by_role", "corr_lat_acc_head_roll")):
            attempt(f"{family} {c}", compare_roles, metrics, value, c, on_missing="drop", family=family, **kw)
        for p in pars:
            col = msi_column(p, msi_quantity)
            attempt(
                f"msi_by_role {p} {c}",
                compare_roles,
                msi_table,
                col,
                c,
                on_missing="drop",
                family="msi_by_role",
                **kw,
            )
    for a, b in combinations(conds, 2):
        attempt(
            f"head_roll_by_condition {a} vs {b}",
            compare_conditions,
            metrics,
            roll,
            a,
            b,
            on_missing="drop",
            family="head_roll_by_condition",
            **kw,
        )
    for p in pars[1:]:
        for c in conds:
            attempt(
                f"msi_by_params {p} vs {pars[0]} {c}",
                compare_params,
                msi_table,
                p,
                pars[0],
                role="driver",
                condition=c,
                msi=msi_quantity,
                family="msi_by_params",
                **kw,
            )
    if misc_fits is not None and len(misc_fits) and {"driver", "passenger"} <= set(misc_fits["role"]):
        for name in fitted_parameters(misc_fits):
            attempt(
                f"misc_fit_by_role {name}",
                compare_roles,
                misc_fits,
                name,
                "all",
                on_missing="drop",
                family="misc_fit_by_role",
                **kw,
            )
    if msi_table is None:
        findings.append(
            Finding(
                "warning",
                "comparison_skipped",
                f"no table holds the MSI quantity {msi_quantity!r}: no MSI comparisons",
                source="statistics",
            )
        )
    if not rows:
        return empty, findings
    table = pd.concat(rows, ignore_index=True)[list(STATS_COLUMNS)]
    if holm:
        table["p_holm"] = np.nan
        for _, idx in table.groupby("family", sort=False).groups.items():
            table.loc[idx, "p_holm"] = adjust_holm(table.loc[idx, "p"].to_numpy())
    table["text"] = [format_result(r) for _, r in table.iterrows()]
    return table, findings
