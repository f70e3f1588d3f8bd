"""The end-of-run summary ``msdata run`` prints."""

from __future__ import annotations

from typing import TYPE_CHECKING

from msdata.runner._gather import RunOutcome, human_data_lines
from msdata.schema import (
    CORR_LAT_ACC_HEAD_ROLL,
    LOO_RMSE_MISC,
    RMS_HEAD_ROLL_DEG,
    RMS_HEAD_ROLL_DEMEANED_DEG,
    RMS_LAT_ACC_M_S2,
    RMSE_MISC,
)

if TYPE_CHECKING:
    import pandas as pd


def summary_text(outcome: RunOutcome) -> str:
    """The end-of-run summary: means by condition and role (over participants: one value per participant
    × condition × role, the statistics' unit), the statistics, counts and paths."""
    lines = [
        f"msdata run: {len(outcome.computed)} drives computed, {len(outcome.cached)} reused "
        f"from cache, {len(outcome.failed)} failed"
        + (", reports unchanged" if outcome.reports_skipped else "")
        + f", {outcome.seconds:.1f} s"
        + (
            "; nothing changed since the last run, so its outputs were kept as they are"
            if outcome.unchanged
            else ""
        )
    ]
    lines += _summary_metrics(outcome.metrics)
    lines += _summary_msi(outcome)
    lines += _summary_stats(outcome.stats)
    lines += _summary_fits(outcome.misc_fits)
    lines += _summary_findings(outcome.findings)
    for did, msg in outcome.failed.items():
        lines.append(f"  FAILED {did}: {msg}")
    lines.append("")
    lines.append(f"outputs in {outcome.out_dir}")
    return "\n".join(lines)


def _number(v: float) -> str:
    """A table number of the summary: three significant digits."""
    return f"{v:.3g}"


def _summary_metrics(m: pd.DataFrame) -> list[str]:
    """The head-roll and a_y means per condition × role over the participants, each participant's value
    the mean over their runs (nothing without runs)."""
    if not len(m):
        return []
    shown = (RMS_HEAD_ROLL_DEG, RMS_HEAD_ROLL_DEMEANED_DEG, CORR_LAT_ACC_HEAD_ROLL, RMS_LAT_ACC_M_S2)
    cols = [c for c in shown if c in m.columns]
    title = "means over participants, each the mean over their runs (roll > 0 right side down; a_y > 0 left):"
    return _means(m, cols, title)


def _summary_msi(outcome: RunOutcome) -> list[str]:
    """The means of the statistics' MSI quantity per condition × role and set, over the exposures
    (participant × condition × role): the exposure or slalom MSI from the exposures table (when the run
    has one), the run MSI as each participant's mean over their runs."""
    from msdata.schema import EXPOSURE_MSI, STATISTIC_MSI, parse_msi_column

    exposures = getattr(outcome, "exposures", None)
    quantity = _stats_msi(outcome.stats) or STATISTIC_MSI[0]
    table = exposures if quantity in EXPOSURE_MSI else outcome.metrics
    if table is None or not len(table):
        return []
    cols = [c for c in table.columns if (parsed := parse_msi_column(str(c))) and parsed[0] == quantity]
    if not cols:
        return []
    unit = "each one exposure" if quantity in EXPOSURE_MSI else "each the mean over their runs"
    title = f"MSI {quantity.replace('_', ' ')} [%], means over participants ({unit}):"
    sets = [parse_msi_column(str(c)) for c in cols]
    return _means(table, cols, title) + human_data_lines([s[1] for s in sets if s is not None])


def _stats_msi(s: pd.DataFrame) -> str | None:
    """The MSI quantity the statistics table compared (from its MSI rows' ``metric``), if any."""
    from msdata.schema import MSI_BY_ROLE, MSI_COLUMNS, parse_msi_column

    if not len(s) or "metric" not in s:
        return None
    stems = {stem: q for q, stem in MSI_COLUMNS.items()}
    for family, metric in zip(s["family"], s["metric"], strict=True):
        parsed = parse_msi_column(str(metric))
        if family == MSI_BY_ROLE and parsed:
            return parsed[0]
        if str(metric) in stems:
            return stems[str(metric)]
    return None


def _means(df: pd.DataFrame, cols: list[str], title: str) -> list[str]:
    """``title`` and the means of ``cols`` per condition × role over the participants' cells
    (:func:`msdata.stats.cell_means`: sound cells, as the statistics), with how many."""
    from msdata.stats import cell_means

    table = cell_means(df, cols).reset_index()
    left_out = int(table.pop("unsound").sum())
    table = table.rename(columns={"cells": "participants"})
    text = table.to_string(index=False, float_format=_number, na_rep="-")
    note = f"  ({left_out} participant × condition × role cells from drives with a critical finding left out)"
    return ["", title, text, *([note] if left_out else [])]


def _summary_stats(s: pd.DataFrame) -> list[str]:
    """One line per comparison of the statistics table, in columns as wide as their longest entry (a
    line saying there is none without comparisons)."""
    lines = [
        "",
        "Wilcoxon signed-rank (paper convention; z > 0: the first-named group tends to be higher; "
        "exact p beside the normal p; Holm within each family):",
    ]
    if not len(s):
        return [*lines, "  no comparison could be computed (the findings say why)"]
    cols = ["family", "metric", "condition"]
    cells = [[str(v) for v in s[c]] for c in cols]
    cells.append([f"{x} vs {y}" for x, y in zip(s["x_label"], s["y_label"], strict=True)])
    widths = [max(len(h), *(len(v) for v in col)) for h, col in zip([*cols, "x vs y"], cells, strict=True)]
    head = "  ".join(h.ljust(w) for h, w in zip([*cols, "x vs y"], widths, strict=True))
    lines.append(f"  {head}  result")
    for k, text in enumerate(s["text"]):
        row = "  ".join(col[k].ljust(w) for col, w in zip(cells, widths, strict=True))
        lines.append(f"  {row}  {text}")
    return lines


def _summary_fits(fits: pd.DataFrame | None) -> list[str]:
    """The personal MISC models' parameters and RMSEs (nothing without a fit)."""
    if fits is None or not len(fits):
        return []
    shown = [c for c in ("b_m_s2", "K", "beta1_s", "beta2_s", RMSE_MISC, LOO_RMSE_MISC) if c in fits]
    table = fits.set_index(["participant", "role"])[shown]
    return [
        "",
        "personal MISC models (fitted to the ratings; RMSE and leave-one-drive-out RMSE, MISC points):",
        table.to_string(float_format=_number),
    ]


def _summary_findings(f: pd.DataFrame) -> list[str]:
    """The findings per severity and every critical one (nothing without findings)."""
    if not len(f):
        return []
    counts = f["severity"].value_counts()
    tally = ", ".join(f"{counts.get(k, 0)} {k}" for k in ("critical", "error", "warning", "info"))
    lines = ["", f"findings: {tally}"]
    for r in f[f["severity"] == "critical"].itertuples():
        where = next((x for x in (r.drive, r.source) if isinstance(x, str) and x), "session")
        lines.append(f"  CRITICAL {where}: {r.message}")
    return lines
