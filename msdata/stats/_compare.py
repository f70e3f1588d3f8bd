"""The paper's group comparisons, computed from the per-run metrics table and the exposures table.

Each participant × condition × role cell (an *exposure*) is reduced to one value first: the mean over
its runs for a per-run quantity, the exposure's own value for a per-exposure quantity (one row per cell:
nothing is averaged over recordings). The Wilcoxon test then pairs those values: by participant for
driver vs passenger (or by the drives both occupants shared, ``pairing="drive"``), by participant ×
role for mild vs hard (all 2n pairs), by participant for two SVC parameter sets. A cell holding a row
whose drive had a critical finding (``sound`` False) is left out unless ``include_unsound``; every pair
left out is named, with the reason, in the ``dropped`` column.

Common parameters
-----------------
The comparisons (:func:`compare_roles`, :func:`compare_conditions`, :func:`compare_params`) share:

metrics
    Per-run metrics table (one row per run × role), or the exposures table for a per-exposure value
    (one row per participant × condition × role).
how
    Aggregation of the runs per participant × role × condition (:func:`aggregate`): ``"mean"`` or
    ``"median"``.
on_missing
    A participant (or drive) with only one of the two sides: ``"raise"`` (default) raises
    :class:`~msdata.errors.DataQualityError` naming them; ``"drop"`` drops them, names them in the
    ``dropped`` column and records a finding in the ``findings`` column.
family
    Value of the ``family`` column.
findings
    A list that receives the comparison's findings as :class:`~msdata.errors.Finding` objects.
include_unsound
    ``False`` (default): a pair with a cell holding a row whose ``sound`` is False (its drive had a
    critical finding) is left out and named in ``dropped`` with its ``unsound_reason``; ``True``:
    kept, and ``dropped`` says it was included.
**options
    The options of the test, :class:`msdata.stats.WilcoxonOptions` (``alternative``, ``correction``,
    ``zero_method``, ``alpha``, ``nan_policy``, ``n_resamples``, ``seed``): the comparison makes one
    such object of them for :func:`msdata.stats.wilcoxon`'s test.

Each returns one row: ``family``, ``metric``, ``condition``, ``pairing``, the
:func:`~msdata.stats.wilcoxon` columns, ``pairs`` (the pairs, in order), ``dropped`` (who was left out
and why) and ``text`` (:func:`format_result`, ``"report"`` style).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Literal, cast

import numpy as np
import pandas as pd

from msdata.errors import DataQualityError, Finding, ParameterError, describe
from msdata.findings import Code
from msdata.schema import (
    DRIVE_MISC_QUANTITIES,
    DRIVE_MSI_QUANTITIES,
    EXPOSURE_MISC_QUANTITIES,
    EXPOSURE_MSI_QUANTITIES,
    MSI_COLUMNS,
    SOUND,
    STATISTIC_MSI,
    STATISTIC_MSI_ALIASES,
    UNSOUND_REASON,
    parse_msi_column,
)
from msdata.stats._signed_rank import WILCOXON_COLUMNS, WilcoxonOptions, wilcoxon_test
from msdata.stats._text import format_result

__all__ = [
    "FAMILIES",
    "ID_COLUMNS",
    "PAIRINGS",
    "STATS_COLUMNS",
    "adjust_holm",
    "aggregate",
    "cell_values",
    "check_one_per_cell",
    "check_pairing",
    "check_table",
    "compare_conditions",
    "compare_params",
    "compare_roles",
    "msi_column",
    "resolve_msi",
]

ID_COLUMNS: tuple[str, ...] = ("participant", "role", "condition")
"""Identifier columns of the metrics and exposures tables that the comparisons need (a cell)."""

from msdata.schema import FAMILIES  # noqa: E402  (re-exported: the families are owned by msdata.schema)

STATS_COLUMNS: tuple[str, ...] = (
    "family",
    "metric",
    "condition",
    "pairing",
    *WILCOXON_COLUMNS,
    "pairs",
    "dropped",
)
"""Columns of the statistics table before the optional ``p_holm`` / ``p_exact_holm`` and the final
``text``."""

PAIRINGS: tuple[str, ...] = ("participant", "drive")
"""How driver and passenger values are paired (``pairing``): a participant's driver value with the same
participant's passenger value (the paper's within-subject design), or the driver and the passenger of
the same drive(s) (the same car motion, two people)."""

How = Literal["mean", "median"]
OnMissing = Literal["raise", "drop"]
Pairing = Literal["participant", "drive"]

_ONE_PER_CELL = {
    *EXPOSURE_MSI_QUANTITIES,
    *EXPOSURE_MISC_QUANTITIES,
    *DRIVE_MSI_QUANTITIES,
    *DRIVE_MISC_QUANTITIES,
}
"""Per-set quantities of one recording or one exposure: never averaged over a cell's rows."""

_DRIVE_IDS = ("drive", "drives")  # the metrics table names a row's drive, the exposures table its drives


# ---------------------------------------------------------------------------------------- helpers
MsiQuantity = Literal[
    "slalom_peak",
    "slalom_end",
    "exposure_peak",
    "exposure_end",
    "run_peak",
    "run_end",
    "drive_peak",
    "drive_end",
    "end",
    "peak",
]
_MSI_ALIASES = {"end": "run_end", "peak": "run_peak", **STATISTIC_MSI_ALIASES}


def resolve_msi(msi: str) -> str:
    """The statistic MSI quantity (:data:`msdata.schema.STATISTIC_MSI`) that ``msi`` names: the older
    names ``drive_peak`` / ``drive_end`` are the exposure quantities
    (:data:`msdata.schema.STATISTIC_MSI_ALIASES`), ``end`` / ``peak`` the run quantities.

    >>> resolve_msi("drive_peak"), resolve_msi("peak"), resolve_msi("slalom_peak")
    ('exposure_peak', 'run_peak', 'slalom_peak')
    """
    quantity = _MSI_ALIASES.get(msi, msi)
    if quantity not in STATISTIC_MSI:
        raise ParameterError(
            describe(
                "unknown MSI quantity",
                field="msi_quantity",
                expected=" / ".join(map(repr, STATISTIC_MSI))
                + " (aliases: "
                + ", ".join(f"{a!r} = {q!r}" for a, q in _MSI_ALIASES.items())
                + ")",
                found=repr(msi),
            )
        )
    return quantity


def msi_column(params: str, msi: MsiQuantity = "end") -> str:
    """Name of the column of MSI quantity ``msi`` (:func:`resolve_msi`: aliases allowed) for parameter set
    ``params`` (:mod:`msdata.schema`).

    >>> msi_column("wada2018"), msi_column("wada2018_driver", "drive_peak")
    ('msi_end_pct__wada2018', 'msi_exposure_peak_pct__wada2018_driver')
    """
    from msdata.schema import msi_column as column

    return column(resolve_msi(msi), params)


def _per_cell(value: str) -> bool:
    """``value`` is a quantity of one recording or exposure (never averaged over a cell's rows)."""
    parsed = parse_msi_column(value)
    return parsed is not None and parsed[0] in _ONE_PER_CELL


def check_table(metrics: object, columns: Sequence[str]) -> pd.DataFrame:
    """``metrics`` if it is a table with the identifier columns and numeric ``columns`` (every missing one
    named at once) and a valid ``sound`` column (when it has one), else a clear error."""
    if not isinstance(metrics, pd.DataFrame):
        raise ParameterError(
            describe(
                "metrics is not a table",
                field="metrics",
                expected="the per-run metrics or the exposures DataFrame (msdata run)",
                found=type(metrics).__name__,
            )
        )
    need = list(dict.fromkeys([*ID_COLUMNS, *columns]))
    missing = [c for c in need if c not in metrics.columns]
    if missing:
        raise ParameterError(
            describe(
                "table lacks columns",
                field=", ".join(missing),
                expected=f"columns {need}",
                found=f"columns {list(metrics.columns)}",
                fix="run quantities come from the metrics table (msi_<end|peak>_pct__<set>), the exposure "
                "and slalom MSI from the exposures table (msi_<exposure|slalom>_<end|peak>_pct__<set>)",
            )
        )
    for c in ID_COLUMNS:
        if metrics[c].isna().any():
            rows = metrics.index[metrics[c].isna()].tolist()
            raise DataQualityError(
                describe(
                    "table has rows without an identifier",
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
    _sound_flags(metrics)
    return metrics


def _sound_flags(table: pd.DataFrame) -> pd.Series:
    """``sound`` of every row as booleans (all True without the column); a value that is not
    True/False is an error naming the rows."""
    if SOUND not in table.columns:
        return pd.Series(True, index=table.index)
    col = table[SOUND]
    ok = col.map(
        lambda v: isinstance(v, bool | np.bool_) or (isinstance(v, int | np.integer) and v in (0, 1))
    )
    if not bool(ok.all()):
        rows = table.index[~ok.to_numpy(dtype=bool)].tolist()
        raise DataQualityError(
            describe(
                "table has rows whose soundness is not True or False",
                field=SOUND,
                expected="True (no critical finding in the row's drive) or False",
                found=f"{col[~ok].iloc[0]!r} in rows {rows[:10]}{'...' if len(rows) > 10 else ''}",
            )
        )
    return col.astype(bool)


def _reasons(table: pd.DataFrame, flags: pd.Series) -> pd.Series:
    """The ``unsound_reason`` of every unsound row (``"sound = False"`` when it gives none), ``""`` for
    a sound row."""
    if UNSOUND_REASON in table.columns:
        given = table[UNSOUND_REASON].map(lambda v: " ".join(str(v).split()) if isinstance(v, str) else "")
    else:
        given = pd.Series("", index=table.index)
    given = given.where(given != "", f"{SOUND} = False")
    return given.where(~flags, "")


def _drive_key(table: pd.DataFrame) -> pd.Series | None:
    """Every row's drive ids as a sorted ``+``-joined key (``drive`` of the metrics table, the
    comma-separated ``drives`` of the exposures table), ``None`` when the table names no drive."""
    for col in _DRIVE_IDS:
        if col in table.columns:
            return table[col].map(
                lambda v: (
                    "+".join(sorted({d.strip() for d in str(v).split(",") if d.strip()}))
                    if isinstance(v, str)
                    else ""
                )
            )
    return None


def check_one_per_cell(table: pd.DataFrame, what: str = "exposures table") -> None:
    """Raise :class:`~msdata.errors.DataQualityError` naming every participant × condition × role cell
    with more than one row of ``table`` (with their ``exposure`` or drive ids): per-exposure values are
    never averaged.

    >>> t = pd.DataFrame({"participant": ["P1", "P1"], "role": "driver", "condition": "hard",
    ...                   "exposure": ["P1-hard-driver", "P1-hard-driver#2"]})
    >>> check_one_per_cell(t)
    Traceback (most recent call last):
    ...
    msdata.errors.DataQualityError: exposures table has more than one row per participant × condition × \
role (field 'participant/condition/role'): expected one row per cell (one value per exposure, never a \
mean over recordings), found P1/hard/driver: 2 rows (P1-hard-driver, P1-hard-driver#2). Fix: build the \
exposures table with one row per participant × condition × role (msdata run's exposures.csv).
    """
    missing = [c for c in ID_COLUMNS if c not in table.columns]
    if missing:
        check_table(table, [])
    size = table.groupby(list(ID_COLUMNS), sort=True, observed=True).size()
    dup = size[size > 1]
    if not len(dup):
        return
    ids = next((c for c in ("exposure", *_DRIVE_IDS) if c in table.columns), None)
    names = []
    for key, n in dup.items():
        pid, role, cond = cast(tuple[Any, Any, Any], key)
        rows = table[(table["participant"] == pid) & (table["role"] == role) & (table["condition"] == cond)]
        which = f" ({', '.join(str(v) for v in rows[ids])})" if ids else ""
        names.append(f"{pid}/{cond}/{role}: {int(n)} rows{which}")
    raise DataQualityError(
        describe(
            f"{what} has more than one row per participant × condition × role",
            field="participant/condition/role",
            expected="one row per cell (one value per exposure, never a mean over recordings)",
            found="; ".join(names),
            fix="build the exposures table with one row per participant × condition × role "
            "(msdata run's exposures.csv)",
        )
    )


def _check_levels(agg: pd.DataFrame, column: str, wanted: Sequence[str], metric: str) -> None:
    have = sorted(agg[column].astype(str).unique().tolist())
    absent = [w for w in wanted if w not in set(agg[column].tolist())]
    if absent:
        raise DataQualityError(
            describe(
                f"no {column} {absent} in the table",
                field=column,
                expected=f"rows with {column} in {list(wanted)} for {metric!r}",
                found=f"{column} values {have}",
            )
        )


def _check_how(how: object) -> None:
    if how not in ("mean", "median"):
        raise ParameterError(
            describe("unknown aggregation", field="how", expected="'mean' or 'median'", found=repr(how))
        )


def _with_row_flags(m: pd.DataFrame, values: Sequence[str]) -> pd.DataFrame:
    """The identifiers and ``values`` of every row with its soundness (``_sound``), its unsound reason
    (``_reason``) and, when the table names drives, its drive key (``_drives``)."""
    flags = _sound_flags(m)
    extra = pd.DataFrame({"_sound": flags, "_reason": _reasons(m, flags)}, index=m.index)
    key = _drive_key(m)
    if key is not None:
        extra["_drives"] = key
    return pd.concat([m[[*ID_COLUMNS, *values]], extra], axis=1)


def aggregate(metrics: pd.DataFrame, value: str, how: How = "mean") -> pd.DataFrame:
    """One value per participant × role × condition (a cell, an exposure): the ``how`` of ``value`` over
    that cell's runs, or the cell's single value for a per-exposure quantity.

    Parameters
    ----------
    metrics
        Per-run metrics table (one row per run × role) or exposures table (one row per participant ×
        condition × role): columns ``participant``, ``role``, ``condition`` and ``value``; optionally
        ``sound`` / ``unsound_reason`` and the drive ids (``drive`` or ``drives``). Every row of a cell
        counts as one run, across sessions and drives.
    value
        Numeric column to aggregate, e.g. ``"rms_head_roll_deg"`` (its unit is kept). A quantity of one
        recording or exposure (``msi_slalom_peak_pct__<set>``, ``msi_exposure_end_pct__<set>``, the drive
        MSI and MISC ...) is never averaged: a cell with two rows of it is a
        :class:`~msdata.errors.DataQualityError` naming them (:func:`check_one_per_cell`), ``how``
        does not apply.
    how
        ``"mean"`` (the default: the mean of the runs, NaN runs skipped) or ``"median"``.

    Returns
    -------
    pandas.DataFrame
        Columns ``participant``, ``role``, ``condition``, ``value`` (aggregated), ``n_runs`` (rows with a
        value), ``n_runs_missing`` (rows whose value is NaN), ``sound`` (every row of the cell is sound;
        True without a ``sound`` column), ``unsound_reason`` (the distinct reasons of its unsound rows,
        ``"; "``-joined, ``""`` when sound) and, when the table names drives, ``drives`` (the cell's
        drive ids, sorted, ``+``-joined). A cell whose runs are all NaN has value NaN (the test then
        drops that pair and says so).

    Examples
    --------
    >>> m = pd.DataFrame({"participant": ["P1"] * 3, "role": ["driver"] * 3,
    ...                   "condition": ["mild"] * 3, "run": [1, 2, 3], "x_deg": [1.0, 2.0, float("nan")]})
    >>> aggregate(m, "x_deg").to_dict("records")  # doctest: +NORMALIZE_WHITESPACE
    [{'participant': 'P1', 'role': 'driver', 'condition': 'mild', 'x_deg': 1.5,
      'n_runs': 2, 'n_runs_missing': 1, 'sound': True, 'unsound_reason': ''}]
    """
    _check_how(how)
    m = check_table(metrics, [value])
    if _per_cell(value):
        check_one_per_cell(m, f"table of {value}")
    work = _with_row_flags(m, [value])
    grouped = work.groupby(list(ID_COLUMNS), sort=True, observed=True)
    out = grouped[value].agg(how).rename(value).to_frame()
    out["n_runs"] = grouped[value].count().astype(int)
    out["n_runs_missing"] = (grouped.size() - grouped[value].count()).astype(int)
    out[SOUND] = grouped["_sound"].all().astype(bool)
    out[UNSOUND_REASON] = grouped["_reason"].agg(_joined_reasons)
    if "_drives" in work.columns:
        out["drives"] = grouped["_drives"].agg(
            lambda d: "+".join(sorted({p for v in d for p in v.split("+") if p}))
        )
    return out.reset_index()


def cell_values(metrics: pd.DataFrame, values: Sequence[str] = (), how: How = "mean") -> pd.DataFrame:
    """One row per participant × role × condition cell: the ``how`` of each of ``values`` over the cell's
    runs, the cell's ``sound`` and ``unsound_reason``, each as :func:`aggregate` gives it for that value
    alone (the same cells in the same order, the same numbers), from one grouping for all the values
    (each :func:`aggregate` costs 25 ms of grouping); no ``values``: the cells and their soundness. A
    per-exposure quantity with two rows in a cell raises as there.

    >>> m = pd.DataFrame({"participant": "P1", "role": "driver", "condition": ["mild", "hard"],
    ...                   "sound": [True, False], "unsound_reason": ["", "d2: critical x"]})
    >>> cell_values(m).to_dict("records")  # doctest: +NORMALIZE_WHITESPACE
    [{'participant': 'P1', 'role': 'driver', 'condition': 'hard', 'sound': False,
      'unsound_reason': 'd2: critical x'},
     {'participant': 'P1', 'role': 'driver', 'condition': 'mild', 'sound': True, 'unsound_reason': ''}]
    """
    _check_how(how)
    m = check_table(metrics, values)
    for v in values:
        if _per_cell(v):
            check_one_per_cell(m, f"table of {v}")
    cols = list(dict.fromkeys(values))
    grouped = _with_row_flags(m, cols).groupby(list(ID_COLUMNS), sort=True, observed=True)
    out = grouped[cols].agg(how) if cols else pd.DataFrame(index=grouped.size().index)
    out[SOUND] = grouped["_sound"].all().astype(bool)
    out[UNSOUND_REASON] = grouped["_reason"].agg(_joined_reasons)
    return out.reset_index()


def _joined_reasons(reasons: Iterable[str]) -> str:
    """A cell's unsound reason: the distinct reasons of its rows, in order, ``"; "``-joined (``""``:
    every row sound)."""
    return "; ".join(dict.fromkeys(x for x in reasons if x))


@dataclass
class _Paired:
    """The pairs of a comparison and what was left out."""

    table: pd.DataFrame  # keys, _x, _y
    findings: list[Finding] = field(default_factory=list)
    dropped: list[str] = field(default_factory=list)  # "P03 (P03-hard: critical run_not_found)"
    included: list[str] = field(default_factory=list)  # unsound pairs kept (include_unsound)

    @property
    def dropped_text(self) -> str:
        """The ``dropped`` column: who was left out and why, then the unsound pairs kept."""
        parts = [", ".join(self.dropped)] if self.dropped else []
        if self.included:
            parts.append("unsound included: " + ", ".join(self.included))
        return "; ".join(parts)


@dataclass(frozen=True)
class _Spec:
    """How one comparison pairs its two sides, and how it names them."""

    keys: tuple[str, ...]  # the pairing keys, e.g. ("participant",) or ("participant", "role")
    sides: tuple[str, str]  # the x and y labels: roles, conditions or parameter sets
    values: tuple[str, str]  # the value column of each side
    what: str  # the comparison as its pairing messages name it
    on_missing: OnMissing
    include_unsound: bool
    nan_reason: str  # why a pair without a value is dropped ("no valid run", "no value")


def _pair_up(agg_x: pd.DataFrame, agg_y: pd.DataFrame, spec: _Spec) -> _Paired:
    """Outer-join the two sides on ``spec.keys``; unmatched keys raise or are dropped, pairs with an
    unsound side are dropped (or kept with ``include_unsound``), each named with the reason."""
    if spec.on_missing not in ("raise", "drop"):
        raise ParameterError(
            describe(
                "invalid option",
                field="on_missing",
                expected="'raise' or 'drop'",
                found=repr(spec.on_missing),
            )
        )
    merged = _merge_sides(agg_x, agg_y, spec)
    out = _Paired(merged.iloc[0:0])
    _drop_unmatched(merged[merged["_merge"] != "both"], spec, out)
    both = _drop_unsound(merged[merged["_merge"] == "both"].reset_index(drop=True), spec, out)
    _note_no_value(both, spec, out)
    out.table = both[[*spec.keys, "_x", "_y"]]
    return out


def _merge_sides(agg_x: pd.DataFrame, agg_y: pd.DataFrame, spec: _Spec) -> pd.DataFrame:
    """Both sides outer-joined on the keys, sorted: ``_x``/``_y`` (values), ``_sx``/``_sy`` (sound),
    ``_rx``/``_ry`` (unsound reasons), ``_merge`` (pandas' indicator) and ``_id`` (the keys as text)."""
    keys = list(spec.keys)
    cols = {SOUND: "_s", UNSOUND_REASON: "_r"}

    def side(agg: pd.DataFrame, value: str, tag: str) -> pd.DataFrame:
        return agg[[*keys, value, SOUND, UNSOUND_REASON]].rename(
            columns={value: f"_{tag}", **{c: f"{v}{tag}" for c, v in cols.items()}}
        )

    merged = side(agg_x, spec.values[0], "x").merge(
        side(agg_y, spec.values[1], "y"), on=keys, how="outer", indicator=True, sort=True
    )
    merged["_id"] = merged[keys].astype(str).agg("/".join, axis=1)
    return merged


def _drop_unmatched(unmatched: pd.DataFrame, spec: _Spec, out: _Paired) -> None:
    """Keys on one side only: raise (``on_missing="raise"``) or record them as dropped in ``out``."""
    if not len(unmatched):
        return
    names = []
    for _, r in unmatched.iterrows():
        present = "x" if r["_merge"] == "left_only" else "y"
        absent = spec.sides[1] if present == "x" else spec.sides[0]
        reason = r[f"_r{present}"]
        names.append(f"{r['_id']} (no {absent}{'; ' + reason if reason else ''})")
    keys, what = "/".join(spec.keys), spec.what
    if spec.on_missing == "raise":
        raise DataQualityError(
            describe(
                "unpaired observations",
                field=keys,
                expected=f"every {keys} on both sides of {what}",
                found=", ".join(names),
                fix="complete the table or pass on_missing='drop' (recorded as a finding)",
            )
        )
    msg = f"{what}: {len(names)} unpaired {keys}: {', '.join(names)}"
    out.findings.append(Code.UNPAIRED_DROPPED.finding(msg, count=len(names), source=what))
    out.dropped += names


def _drop_unsound(both: pd.DataFrame, spec: _Spec, out: _Paired) -> pd.DataFrame:
    """The pairs without an unsound side (all of them with ``include_unsound``), those left out or kept
    recorded in ``out`` with their reasons."""
    unsound = ~(both["_sx"].astype(bool) & both["_sy"].astype(bool))
    if not unsound.any():
        return both
    names = []
    for _, r in both[unsound].iterrows():
        reasons = dict.fromkeys(x for part in (r["_rx"], r["_ry"]) for x in str(part).split("; ") if x)
        names.append(f"{r['_id']} ({'; '.join(reasons)})")
    if spec.include_unsound:
        msg = f"{len(names)} unsound pair(s) included (include_unsound): {', '.join(names)}"
        out.findings.append(Code.UNSOUND_INCLUDED.finding(msg, count=len(names), source=spec.what))
        out.included += names
        return both
    msg = f"{len(names)} unsound pair(s) dropped: {', '.join(names)}"
    out.findings.append(Code.UNSOUND_DROPPED.finding(msg, count=len(names), source=spec.what))
    out.dropped += names
    return both[~unsound].reset_index(drop=True)


def _note_no_value(both: pd.DataFrame, spec: _Spec, out: _Paired) -> None:
    """Record the pairs with a side without value (all its runs NaN) in ``out``: the test drops them."""
    nan_rows = both[both["_x"].isna() | both["_y"].isna()]
    if not len(nan_rows):
        return
    names = nan_rows["_id"].tolist()
    out.findings.append(
        Code.NO_VALID_RUNS.finding(
            f"{spec.what}: no valid run (all NaN) for {', '.join(names)}; pair(s) dropped",
            count=len(names),
            source=spec.what,
        )
    )
    out.dropped += [f"{n} ({spec.nan_reason})" for n in names]


def _run_test(
    paired: _Paired,
    spec: _Spec,
    *,
    family: str,
    metric: str,
    condition: str,
    options: Mapping[str, Any],
    sink: list[Finding] | None = None,
) -> pd.DataFrame:
    """The test of the pairs (``options``: :class:`~msdata.stats.WilcoxonOptions`) as one row of the
    statistics table, its findings (the pairing's first) also handed to ``sink``."""
    x_label, y_label = spec.sides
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
    test = WilcoxonOptions(**options)
    table, keys = paired.table, list(spec.keys)
    try:
        res, own = wilcoxon_test(table["_x"], table["_y"], test, x_label=x_label, y_label=y_label)
    except DataQualityError as err:
        dropped = f" (dropped: {paired.dropped_text})" if paired.dropped_text else ""
        raise DataQualityError(f"{what}: {err}{dropped}") from err
    every = [*paired.findings, *own]
    res["findings"] = "; ".join(str(f) for f in every)
    if sink is not None:
        sink.extend(f.at() if f.source else replace(f, source=what) for f in every)
    res.insert(0, "pairing", "/".join("drive" if k == "drives" else k for k in keys))
    res.insert(0, "condition", condition)
    res.insert(0, "metric", metric)
    res.insert(0, "family", family)
    ids = table[keys].astype(str).agg("/".join, axis=1) if len(table) else pd.Series(dtype=str)
    res["pairs"] = ",".join(ids.tolist())
    res["dropped"] = paired.dropped_text
    res["text"] = format_result(res, "report")
    return res


def _nan_reason(value: str) -> str:
    return "no value" if _per_cell(value) else "no valid run"


def check_pairing(pairing: object) -> None:
    """``pairing`` is one of :data:`PAIRINGS`, else a :class:`~msdata.errors.ParameterError`."""
    if pairing not in PAIRINGS:
        raise ParameterError(
            describe(
                "unknown pairing",
                field="pairing",
                expected=" / ".join(map(repr, PAIRINGS)),
                found=repr(pairing),
            )
        )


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
    pairing: Pairing = "participant",
    include_unsound: bool = False,
    **options: Any,
) -> pd.DataFrame:
    """Driver vs passenger in one condition, paired by participant (each participant in both roles) or
    by drive.

    Parameters
    ----------
    metrics, how, on_missing, family, findings, include_unsound, **options
        As every comparison: *Common parameters* of :mod:`msdata.stats._compare`.
    value
        Metric column, e.g. ``"rms_head_roll_deg"``, ``"corr_lat_acc_head_roll"``,
        ``"msi_slalom_peak_pct__wada2018"`` (exposures).
    condition
        Condition to test, e.g. ``"mild"``.
    x_role, y_role
        The two roles; d = x − y, z > 0 when ``x_role`` tends to be higher.
    pairing
        ``"participant"`` (default, the paper's design): a participant's ``x_role`` value against the
        same participant's ``y_role`` value (two different drives: the person is the same, the car's
        motion is not). ``"drive"``: the ``x_role`` and ``y_role`` of the same drive(s), two people
        under the same car motion; a cell pairs with the other role's cell that consists of exactly the
        same drives (the ``drive`` column of the metrics table, ``drives`` of the exposures table).

    Returns
    -------
    pandas.DataFrame
        One row (*Common parameters*); ``pairing`` is ``"participant"`` or ``"drive"``, ``pairs`` the
        participant ids or the drive ids.
    """
    check_pairing(pairing)
    sub = _role_cells(metrics, value, condition, (x_role, y_role), how)
    keys = _role_keys(sub, pairing, metrics, (x_role, y_role), value)
    what = f"{value} [{condition}] {x_role} vs {y_role}"
    spec = _Spec(
        keys, (x_role, y_role), (value, value), what, on_missing, include_unsound, _nan_reason(value)
    )
    paired = _pair_up(sub[sub["role"] == x_role], sub[sub["role"] == y_role], spec)
    return _run_test(
        paired, spec, family=family, metric=value, condition=str(condition), options=options, sink=findings
    )


def _role_cells(
    metrics: pd.DataFrame, value: str, condition: str, roles: tuple[str, str], how: How
) -> pd.DataFrame:
    """The cells of ``condition`` (:func:`aggregate`), checked to hold the condition and both roles."""
    agg = aggregate(metrics, value, how)
    _check_levels(agg, "condition", [condition], value)
    sub = agg[agg["condition"] == condition]
    _check_levels(sub, "role", list(roles), f"{value} in {condition}")
    return sub


def _role_keys(
    sub: pd.DataFrame, pairing: Pairing, metrics: pd.DataFrame, roles: tuple[str, str], value: str
) -> tuple[str, ...]:
    """The pairing keys of a role comparison: the participant, or the drives (checked: known, and one
    cell per role and set of drives)."""
    if pairing != "drive":
        return ("participant",)
    if "drives" not in sub.columns:
        raise ParameterError(
            describe(
                "pairing by drive needs the drive ids",
                field="pairing",
                expected="a 'drive' column (metrics) or a 'drives' column (exposures)",
                found=f"columns {list(metrics.columns)}",
                fix="pass the table msdata run wrote, or pairing='participant'",
            )
        )
    _check_unique_drives(sub, roles, value)
    return ("drives",)


def _check_unique_drives(sub: pd.DataFrame, roles: Sequence[str], value: str) -> None:
    """With ``pairing="drive"`` each role has at most one cell per set of drives."""
    for role in roles:
        cells = sub[sub["role"] == role]
        dup = cells[cells.duplicated("drives", keep=False)]
        if len(dup):
            names = [f"{d}: {', '.join(g['participant'])}" for d, g in dup.groupby("drives", sort=True)]
            raise DataQualityError(
                describe(
                    f"two {role}s in the same drives",
                    field="drives",
                    expected=f"one {role} per drive for {value!r} paired by drive",
                    found="; ".join(names),
                )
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
    include_unsound: bool = False,
    **options: Any,
) -> pd.DataFrame:
    """Condition ``a`` vs condition ``b``, paired by participant × role (all 2n pairs by default).

    Parameters
    ----------
    metrics, how, on_missing, family, findings, include_unsound, **options
        As every comparison: *Common parameters* of :mod:`msdata.stats._compare`.
    value
        Metric column, as in :func:`compare_roles`.
    a, b
        The two conditions; d = a − b, z > 0 when ``a`` tends to be higher.
    role
        ``None`` (default, the paper): every participant × role is one pair (n = 12 for 6
        participants in both roles); a role name restricts the test to that role.

    Returns
    -------
    pandas.DataFrame
        One row as :func:`compare_roles`; ``condition`` is ``"<a> vs <b>"`` (plus ``" (<role>)"``),
        ``pairing`` is ``"participant/role"``.
    """
    agg = aggregate(metrics, value, how)
    _check_levels(agg, "condition", [a, b], value)
    label = f"{a} vs {b}"
    if role is not None:
        _check_levels(agg, "role", [role], value)
        agg = agg[agg["role"] == role]
        label += f" ({role})"
    keys, sides = ("participant", "role"), (str(a), str(b))
    spec = _Spec(
        keys, sides, (value, value), f"{value} [{label}]", on_missing, include_unsound, _nan_reason(value)
    )
    paired = _pair_up(agg[agg["condition"] == a], agg[agg["condition"] == b], spec)
    return _run_test(
        paired, spec, family=family, metric=value, condition=label, options=options, sink=findings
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
    include_unsound: bool = False,
    label: str | None = None,
    **options: Any,
) -> pd.DataFrame:
    """MSI predicted with SVC parameter set ``params_a`` vs ``params_b`` for one role, paired by participant
    (the same exposure under two models).

    Parameters
    ----------
    metrics
        Per-run metrics table (run quantities) or exposures table (exposure and slalom quantities) with
        the columns :func:`msi_column` of both sets.
    params_a, params_b
        SVC parameter-set names; d = MSI_a − MSI_b (%), z > 0 when ``params_a`` predicts more.
    role
        Role whose cells are used (the paper: ``"driver"``).
    condition
        One condition, or ``None`` to pool: every participant × condition is then one pair.
    msi
        The MSI quantity (:func:`resolve_msi`): ``"slalom_peak"``, ``"slalom_end"``,
        ``"exposure_peak"``, ``"exposure_end"`` (one value per exposure), ``"run_peak"`` /
        ``"peak"``, ``"run_end"`` / ``"end"`` (mean over the cell's runs); ``"drive_peak"`` /
        ``"drive_end"`` are the exposure quantities.
    how, family, findings, include_unsound, **options
        As every comparison: *Common parameters* of :mod:`msdata.stats._compare`.
    label
        The ``condition`` column (default: the condition, or ``"all"`` when pooled).

    Returns
    -------
    pandas.DataFrame
        One row as :func:`compare_roles`; ``metric`` is the column stem (e.g. ``"msi_slalom_peak_pct"``),
        the labels are the parameter-set names, ``pairing`` is ``"participant"`` (or
        ``"participant/condition"`` when pooled).
    """
    quantity = resolve_msi(msi)
    cols = (msi_column(params_a, msi), msi_column(params_b, msi))
    check_table(metrics, list(cols))
    agg_a, agg_b, keys, shown = _params_cells(metrics, cols, role, condition, how)
    stem = MSI_COLUMNS[quantity]
    what = f"{stem} [{label or f'{shown}, {role}'}] {params_a} vs {params_b}"
    spec = _Spec(keys, (params_a, params_b), cols, what, "raise", include_unsound, _nan_reason(cols[0]))
    paired = _pair_up(agg_a, agg_b, spec)
    shown = label if label is not None else shown
    return _run_test(
        paired, spec, family=family, metric=stem, condition=shown, options=options, sink=findings
    )


def _params_cells(
    metrics: pd.DataFrame, cols: tuple[str, str], role: str, condition: str | None, how: How
) -> tuple[pd.DataFrame, pd.DataFrame, tuple[str, ...], str]:
    """Both sets' cells of ``role`` in ``condition`` (or pooled), the pairing keys and the condition shown."""
    agg_a, agg_b = aggregate(metrics, cols[0], how), aggregate(metrics, cols[1], how)
    _check_levels(agg_a, "role", [role], cols[0])
    agg_a, agg_b = agg_a[agg_a["role"] == role], agg_b[agg_b["role"] == role]
    if condition is None:
        return agg_a, agg_b, ("participant", "condition"), "all"
    _check_levels(agg_a, "condition", [condition], f"{cols[0]} ({role})")
    agg_a, agg_b = agg_a[agg_a["condition"] == condition], agg_b[agg_b["condition"] == condition]
    return agg_a, agg_b, ("participant",), str(condition)


# ---------------------------------------------------------------------------------------- Holm
def adjust_holm(p: Sequence[float] | np.ndarray | pd.Series) -> np.ndarray:
    """Holm (1979) step-down adjusted p-values (the values of ``pingouin.multicomp(p, method="holm")``,
    computed here without importing pingouin; tested against it).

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
    adjusted = np.full(arr.shape, np.nan)
    finite = ~np.isnan(arr)
    vals = arr[finite]
    order = np.argsort(vals)
    step = np.empty(vals.size)
    step[order] = np.maximum.accumulate(vals[order] * np.arange(vals.size, 0, -1))
    adjusted[finite] = np.minimum(step, 1.0)
    return adjusted
