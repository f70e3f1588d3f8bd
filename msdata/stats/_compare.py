"""The paper's group comparisons, computed from the per-run metrics table (CONTRIBUTING.md).

Runs are aggregated first, one value per participant × role × condition (the mean over runs by
default); the Wilcoxon test then pairs those values: by participant for driver vs passenger, by
participant × role for mild vs hard (all 2n pairs), by participant for two SVC parameter sets.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Any, Literal

import numpy as np
import pandas as pd

from msdata.errors import DataQualityError, Finding, ParameterError, describe
from msdata.schema import EXPOSURE_MSI
from msdata.stats._signed_rank import WILCOXON_COLUMNS, wilcoxon_test
from msdata.stats._text import format_result

__all__ = [
    "FAMILIES",
    "ID_COLUMNS",
    "STATS_COLUMNS",
    "adjust_holm",
    "aggregate",
    "check_table",
    "compare_conditions",
    "compare_params",
    "compare_roles",
    "msi_column",
]

ID_COLUMNS: tuple[str, ...] = ("participant", "role", "condition")
"""Identifier columns of the metrics table that the comparisons need (a run's cell)."""

from msdata.schema import FAMILIES  # noqa: E402  (re-exported: the families are owned by msdata.schema)

STATS_COLUMNS: tuple[str, ...] = (
    "family",
    "metric",
    "condition",
    *WILCOXON_COLUMNS,
    "pairs",
)
"""Columns of the statistics table before the optional ``p_holm`` and the final ``text``."""

How = Literal["mean", "median"]
OnMissing = Literal["raise", "drop"]


# ---------------------------------------------------------------------------------------- helpers
MsiQuantity = Literal["end", "peak", "run_end", "run_peak", "drive_end", "drive_peak"]
_MSI_ALIASES = {"end": "run_end", "peak": "run_peak"}


def msi_column(params: str, msi: MsiQuantity = "end") -> str:
    """Name of the column of MSI quantity ``msi`` for parameter set ``params`` (:mod:`msdata.schema`;
    ``"end"`` / ``"peak"`` are the run quantities ``"run_end"`` / ``"run_peak"``).

    >>> msi_column("wada2018"), msi_column("wada2018_driver", "drive_peak")
    ('msi_end_pct__wada2018', 'msi_drive_peak_pct__wada2018_driver')
    """
    from msdata.schema import msi_column as column

    quantity = _MSI_ALIASES.get(msi, msi)
    if quantity not in ("run_end", "run_peak", "drive_end", "drive_peak", *EXPOSURE_MSI):
        raise ParameterError(
            describe(
                "unknown MSI quantity",
                field="msi",
                expected="'drive_peak', 'drive_end', 'run_peak' or 'run_end' ('end'/'peak' for the run)",
                found=repr(msi),
            )
        )
    return column(quantity, params)


def check_table(metrics: object, columns: Sequence[str]) -> pd.DataFrame:
    """``metrics`` if it is a table with the identifier columns and numeric ``columns`` (every missing one
    named at once), else a clear error."""
    if not isinstance(metrics, pd.DataFrame):
        raise ParameterError(
            describe(
                "metrics is not a table",
                field="metrics",
                expected="the per-run metrics DataFrame (msdata.metrics)",
                found=type(metrics).__name__,
            )
        )
    need = list(dict.fromkeys([*ID_COLUMNS, *columns]))
    missing = [c for c in need if c not in metrics.columns]
    if missing:
        raise ParameterError(
            describe(
                "metrics table lacks columns",
                field=", ".join(missing),
                expected=f"columns {need}",
                found=f"columns {list(metrics.columns)}",
                fix="compute them with msdata.metrics (MSI columns are msi_<end|peak>_pct__<params>)",
            )
        )
    for c in ID_COLUMNS:
        if metrics[c].isna().any():
            rows = metrics.index[metrics[c].isna()].tolist()
            raise DataQualityError(
                describe(
                    "metrics table has rows without an identifier",
                    field=c,
                    expected="a value in every row",
                    found=f"missing in rows {rows[:10]}{'...' if len(rows) > 10 else ''}",
                )
            )
    for c in columns:
        if not pd.api.types.is_numeric_dtype(metrics[c]) or pd.api.types.is_bool_dtype(metrics[c]):
            raise ParameterError(
                describe(
                    "metric column is not numeric",
                    field=c,
                    expected="numbers (NaN for a missing value)",
                    found=f"dtype {metrics[c].dtype}",
                )
            )
    return metrics


def _check_levels(agg: pd.DataFrame, column: str, wanted: Sequence[str], metric: str) -> None:
    have = sorted(agg[column].astype(str).unique().tolist())
    absent = [w for w in wanted if w not in set(agg[column].tolist())]
    if absent:
        raise DataQualityError(
            describe(
                f"no {column} {absent} in the metrics table",
                field=column,
                expected=f"rows with {column} in {list(wanted)} for {metric!r}",
                found=f"{column} values {have}",
            )
        )


def aggregate(metrics: pd.DataFrame, value: str, how: How = "mean") -> pd.DataFrame:
    """One value per participant × role × condition: the ``how`` of ``value`` over that cell's runs.

    Parameters
    ----------
    metrics
        Per-run metrics table (one row per run × role; CONTRIBUTING.md): columns ``participant``,
        ``role``, ``condition`` and ``value``. Every row of a cell counts as one run, across
        sessions and drives.
    value
        Numeric column to aggregate, e.g. ``"rms_head_roll_deg"`` (its unit is kept).
    how
        ``"mean"`` (the default: the mean of the runs, NaN runs skipped) or ``"median"``.

    Returns
    -------
    pandas.DataFrame
        Columns ``participant``, ``role``, ``condition``, ``value`` (aggregated), ``n_runs`` (runs
        with a value) and ``n_runs_missing`` (runs whose value is NaN). A cell whose runs are all
        NaN has value NaN (the test then drops that pair and says so).

    Examples
    --------
    >>> m = pd.DataFrame({"participant": ["P1"] * 3, "role": ["driver"] * 3,
    ...                   "condition": ["mild"] * 3, "run": [1, 2, 3], "x_deg": [1.0, 2.0, float("nan")]})
    >>> aggregate(m, "x_deg").to_dict("records")  # doctest: +NORMALIZE_WHITESPACE
    [{'participant': 'P1', 'role': 'driver', 'condition': 'mild', 'x_deg': 1.5,
      'n_runs': 2, 'n_runs_missing': 1}]
    """
    if how not in ("mean", "median"):
        raise ParameterError(
            describe("unknown aggregation", field="how", expected="'mean' or 'median'", found=repr(how))
        )
    m = check_table(metrics, [value])
    grouped = m.groupby(list(ID_COLUMNS), sort=True, observed=True)[value]
    out = grouped.agg(how).rename(value).to_frame()
    out["n_runs"] = grouped.count().astype(int)
    out["n_runs_missing"] = (grouped.size() - grouped.count()).astype(int)
    return out.reset_index()


def _pair_up(
    agg_x: pd.DataFrame,
    agg_y: pd.DataFrame,
    *,
    keys: list[str],
    value_x: str,
    value_y: str,
    what: str,
    on_missing: OnMissing,
    sides: tuple[str, str],
) -> tuple[pd.DataFrame, list[Finding]]:
    """Outer-join the two sides on ``keys``; unmatched keys raise or become findings."""
    if on_missing not in ("raise", "drop"):
        raise ParameterError(
            describe(
                "invalid option", field="on_missing", expected="'raise' or 'drop'", found=repr(on_missing)
            )
        )
    left = agg_x[[*keys, value_x]].rename(columns={value_x: "_x"})
    right = agg_y[[*keys, value_y]].rename(columns={value_y: "_y"})
    merged = left.merge(right, on=keys, how="outer", indicator=True, sort=True)
    findings: list[Finding] = []
    unmatched = merged[merged["_merge"] != "both"]
    if len(unmatched):
        names = [
            "/".join(str(v) for v in r[keys])
            + f" (no {sides[0] if r['_merge'] == 'right_only' else sides[1]})"
            for _, r in unmatched.iterrows()
        ]
        msg = f"{what}: {len(names)} unpaired {'/'.join(keys)}: {', '.join(names)}"
        if on_missing == "raise":
            raise DataQualityError(
                describe(
                    "unpaired observations",
                    field="/".join(keys),
                    expected=f"every {'/'.join(keys)} on both sides of {what}",
                    found=", ".join(names),
                    fix="complete the metrics table or pass on_missing='drop' (recorded as a finding)",
                )
            )
        findings.append(Finding("warning", "unpaired_dropped", msg, count=len(names), source=what))
    paired = merged[merged["_merge"] == "both"].drop(columns="_merge").reset_index(drop=True)
    nan_rows = paired[paired["_x"].isna() | paired["_y"].isna()]
    if len(nan_rows):
        names = ["/".join(str(v) for v in r[keys]) for _, r in nan_rows.iterrows()]
        findings.append(
            Finding(
                "warning",
                "no_valid_runs",
                f"{what}: no valid run (all NaN) for {', '.join(names)}; pair(s) dropped",
                count=len(names),
                source=what,
            )
        )
    return paired, findings


def _run_test(
    paired: pd.DataFrame,
    keys: list[str],
    findings: list[Finding],
    *,
    family: str,
    metric: str,
    condition: str,
    x_label: str,
    y_label: str,
    options: dict[str, Any],
    sink: list[Finding] | None = None,
) -> pd.DataFrame:
    what = f"{metric} [{condition}] {x_label} vs {y_label}"
    reserved = sorted({"x_label", "y_label", "x", "y"} & set(options))
    if reserved:
        raise ParameterError(
            describe(
                "option is set by the comparison itself",
                field=", ".join(reserved),
                expected="msdata.stats.wilcoxon options only (alternative, correction, zero_method, ...)",
                found=f"{reserved} passed for {what}",
            )
        )
    try:
        res, own = wilcoxon_test(paired["_x"], paired["_y"], x_label=x_label, y_label=y_label, **options)
    except DataQualityError as err:
        raise DataQualityError(f"{what}: {err}") from err
    every = [*findings, *own]
    res["findings"] = "; ".join(str(f) for f in every)
    if sink is not None:
        sink.extend(f.at() if f.source else replace(f, source=what) for f in every)
    res.insert(0, "condition", condition)
    res.insert(0, "metric", metric)
    res.insert(0, "family", family)
    ids = paired[keys].astype(str).agg("/".join, axis=1) if len(paired) else pd.Series(dtype=str)
    res["pairs"] = ",".join(ids.tolist())
    res["text"] = format_result(res)
    return res


# ---------------------------------------------------------------------------------------- comparisons
def compare_roles(
    metrics: pd.DataFrame,
    value: str,
    condition: str,
    *,
    x_role: str = "driver",
    y_role: str = "passenger",
    how: How = "mean",
    on_missing: OnMissing = "raise",
    family: str = "",
    findings: list[Finding] | None = None,
    **options: Any,
) -> pd.DataFrame:
    """Driver vs passenger in one condition, paired by participant (each participant in both roles).

    Parameters
    ----------
    metrics
        Per-run metrics table (CONTRIBUTING.md).
    value
        Metric column, e.g. ``"rms_head_roll_deg"``, ``"corr_lat_acc_head_roll"``,
        ``"msi_end_pct__wada2018"``.
    condition
        Condition to test, e.g. ``"mild"``.
    x_role, y_role
        The two roles; d = x − y, z > 0 when ``x_role`` tends to be higher.
    how
        Aggregation of runs per participant × role × condition (:func:`aggregate`).
    on_missing
        A participant with only one of the roles in ``condition``: ``"raise"`` (default) raises
        :class:`~msdata.errors.DataQualityError` naming them; ``"drop"`` drops them and records a
        finding in the ``findings`` column.
    family
        Value of the ``family`` column.
    **options
        Passed to :func:`msdata.stats.wilcoxon` (``alternative``, ``correction``, ``zero_method``,
        ``alpha``, ``nan_policy`` ...).

    Returns
    -------
    pandas.DataFrame
        One row: ``family``, ``metric``, ``condition``, the :func:`~msdata.stats.wilcoxon` columns,
        ``pairs`` (the participants paired, in order) and ``text`` (:func:`format_result`, paper
        style).
    """
    agg = aggregate(metrics, value, how)
    _check_levels(agg, "condition", [condition], value)
    sub = agg[agg["condition"] == condition]
    _check_levels(sub, "role", [x_role, y_role], f"{value} in {condition}")
    what = f"{value} [{condition}] {x_role} vs {y_role}"
    paired, pair_findings = _pair_up(
        sub[sub["role"] == x_role],
        sub[sub["role"] == y_role],
        keys=["participant"],
        value_x=value,
        value_y=value,
        what=what,
        on_missing=on_missing,
        sides=(x_role, y_role),
    )
    return _run_test(
        paired,
        ["participant"],
        pair_findings,
        family=family,
        metric=value,
        condition=str(condition),
        x_label=x_role,
        y_label=y_role,
        options=options,
        sink=findings,
    )


def compare_conditions(
    metrics: pd.DataFrame,
    value: str,
    a: str = "mild",
    b: str = "hard",
    *,
    role: str | None = None,
    how: How = "mean",
    on_missing: OnMissing = "raise",
    family: str = "",
    findings: list[Finding] | None = None,
    **options: Any,
) -> pd.DataFrame:
    """Condition ``a`` vs condition ``b``, paired by participant × role (all 2n pairs by default).

    Parameters
    ----------
    metrics, value, how, on_missing, family, **options
        As in :func:`compare_roles`.
    a, b
        The two conditions; d = a − b, z > 0 when ``a`` tends to be higher.
    role
        ``None`` (default, the paper): every participant × role is one pair (n = 12 for 6
        participants in both roles); a role name restricts the test to that role.

    Returns
    -------
    pandas.DataFrame
        One row as :func:`compare_roles`; ``condition`` is ``"<a> vs <b>"`` (plus ``" (<role>)"``).
    """
    agg = aggregate(metrics, value, how)
    _check_levels(agg, "condition", [a, b], value)
    label = f"{a} vs {b}"
    if role is not None:
        _check_levels(agg, "role", [role], value)
        agg = agg[agg["role"] == role]
        label += f" ({role})"
    what = f"{value} [{label}]"
    paired, pair_findings = _pair_up(
        agg[agg["condition"] == a],
        agg[agg["condition"] == b],
        keys=["participant", "role"],
        value_x=value,
        value_y=value,
        what=what,
        on_missing=on_missing,
        sides=(str(a), str(b)),
    )
    return _run_test(
        paired,
        ["participant", "role"],
        pair_findings,
        family=family,
        metric=value,
        condition=label,
        x_label=str(a),
        y_label=str(b),
        options=options,
        sink=findings,
    )


def compare_params(
    metrics: pd.DataFrame,
    params_a: str = "wada2018",
    params_b: str = "wada2018_driver",
    role: str = "driver",
    condition: str | None = None,
    *,
    msi: MsiQuantity = "end",
    how: How = "mean",
    family: str = "",
    findings: list[Finding] | None = None,
    **options: Any,
) -> pd.DataFrame:
    """MSI predicted with SVC parameter set ``params_a`` vs ``params_b`` for one role, paired by participant.

    Parameters
    ----------
    metrics
        Per-run metrics table (or per-drive table for the drive quantities) with the columns
        :func:`msi_column` of both sets.
    params_a, params_b
        SVC parameter-set names; d = MSI_a − MSI_b (%), z > 0 when ``params_a`` predicts more.
    role
        Role whose runs are used (the paper: ``"driver"``).
    condition
        One condition, or ``None`` to pool: every participant × condition is then one pair.
    msi
        The MSI quantity: ``"end"`` / ``"run_end"`` (MSI at the end of the run, %), ``"peak"`` /
        ``"run_peak"`` (its maximum with the rest, %), ``"drive_end"``, ``"drive_peak"`` (the model run
        over the whole drive).
    how, family, **options
        As in :func:`compare_roles`.

    Returns
    -------
    pandas.DataFrame
        One row as :func:`compare_roles`; ``metric`` is the column stem (e.g. ``"msi_peak_pct"``), the
        labels are the parameter-set names.
    """
    col_a, col_b = msi_column(params_a, msi), msi_column(params_b, msi)
    check_table(metrics, [col_a, col_b])
    agg_a, agg_b = aggregate(metrics, col_a, how), aggregate(metrics, col_b, how)
    _check_levels(agg_a, "role", [role], col_a)
    keys = ["participant"]
    agg_a, agg_b = agg_a[agg_a["role"] == role], agg_b[agg_b["role"] == role]
    if condition is None:
        keys.append("condition")
        label = "all"
    else:
        _check_levels(agg_a, "condition", [condition], f"{col_a} ({role})")
        agg_a, agg_b = agg_a[agg_a["condition"] == condition], agg_b[agg_b["condition"] == condition]
        label = str(condition)
    from msdata.schema import MSI_COLUMNS

    stem = MSI_COLUMNS[_MSI_ALIASES.get(msi, msi)]
    what = f"{stem} [{label}, {role}] {params_a} vs {params_b}"
    paired, pair_findings = _pair_up(
        agg_a,
        agg_b,
        keys=keys,
        value_x=col_a,
        value_y=col_b,
        what=what,
        on_missing="raise",
        sides=(params_a, params_b),
    )
    return _run_test(
        paired,
        keys,
        pair_findings,
        family=family,
        metric=stem,
        condition=label,
        x_label=f"{params_a}",
        y_label=f"{params_b}",
        options=options,
        sink=findings,
    )


# ---------------------------------------------------------------------------------------- Holm
def adjust_holm(p: Sequence[float] | np.ndarray | pd.Series) -> np.ndarray:
    """Holm (1979) step-down adjusted p-values (``pingouin.multicomp(p, method="holm")``).

    With the m finite p-values sorted, p₍₁₎ ≤ … ≤ p₍ₘ₎: p̃₍ᵢ₎ = min(1, max_{j≤i} (m − j + 1)·p₍ⱼ₎).
    NaN stays NaN and does not count in m.

    >>> adjust_holm([0.01, 0.04, 0.03]).round(3).tolist()
    [0.03, 0.06, 0.06]
    """
    arr = np.asarray(p, dtype=np.float64)
    if arr.ndim != 1:
        raise ParameterError(
            describe("p-values are not a vector", field="p", expected="1-D", found=f"shape {arr.shape}")
        )
    if arr.size == 0 or np.all(np.isnan(arr)):
        return arr.copy()
    import pingouin

    _, adjusted = pingouin.multicomp(arr, method="holm")
    return np.minimum(np.asarray(adjusted, dtype=np.float64), 1.0)
