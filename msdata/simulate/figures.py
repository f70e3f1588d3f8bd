"""Figures and files of the simulation study: Fig. 5 and Fig. 6 as PNG, PDF and CSV (atomic writes).

matplotlib is imported lazily with the Agg backend, so these work without a display.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from msdata.fileio import atomic_path, atomic_write_text
from msdata.simulate.study import Fig5Result, find_min_amplitude, sweep_output

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

__all__ = ["plot_fig5", "plot_fig6", "write_fig5", "write_fig6"]

_COLOURS = {"compliant": "tab:red", "vertical": "tab:blue", "resistant": "tab:green", "gia": "tab:purple"}
_LABELS = {
    "compliant": "compliant (head fixed to the car, φ_h = φ_v)",
    "vertical": "vertical (φ_h = 0)",
    "resistant": "resistant (φ_h = −φ_v)",
    "gia": "GIA (head z along the GIA, φ_h = −atan(a_y/g))",
}


def _figure(width: float = 7.0, height: float = 4.5) -> Figure:
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), layout="constrained")


def plot_fig5(result: Fig5Result, *, title: str | None = None) -> Figure:
    """MSI time course of the four head conditions (the paper's Fig. 5).

    Parameters
    ----------
    result
        Output of :func:`~msdata.simulate.study.simulate_fig5`.
    title
        Figure title (default names the stimulus).

    Returns
    -------
    matplotlib.figure.Figure
    """
    tc, o = result.time_course, result.output
    fig = _figure()
    ax = fig.add_subplot()
    for cond, grp in tc.groupby("condition", sort=False):
        ax.plot(
            grp["t_s"] / 60.0,
            grp[o.series],
            color=_COLOURS.get(str(cond)),
            label=_LABELS.get(str(cond), str(cond)),
        )
    moving = tc[tc["phase"] == "slalom"]
    if len(moving) and (tc["phase"] == "stopped").any():
        t_stop = float(moving["t_s"].max()) / 60.0
        ax.axvline(t_stop, color="0.4", ls="--", lw=1)
        ax.text(
            t_stop, ax.get_ylim()[1] * 0.98, " motion stops", va="top", ha="left", fontsize=8, color="0.3"
        )
    ax.set_xlabel("time [min]")
    ax.set_ylabel(f"predicted {o.axis_label}")
    ax.set_xlim(0, float(tc["t_s"].max()) / 60.0)
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(
        fontsize=8,
        loc="upper left",
        title="head roll φ_h (earth vertical, > 0 right side down)",
        title_fontsize=8,
    )
    ax.set_title(title or f"Fig. 5: simulated {o.name}, slalom then stopped (6-DOF SVC)", fontsize=10)
    return fig


def plot_fig6(
    sweep: pd.DataFrame, *, fig5_summary: pd.DataFrame | None = None, title: str | None = None
) -> Figure:
    """Peak MSI against the head-roll amplitude (the paper's Fig. 6).

    Parameters
    ----------
    sweep
        Output of :func:`~msdata.simulate.study.simulate_fig6`.
    fig5_summary
        Optional Fig. 5 summary: the four conditions are then marked at their equivalent amplitudes
        (compliant −max|φ_v|, vertical 0, resistant +max|φ_v|, GIA its peak roll).
    title
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    s, o = sweep.sort_values("amplitude_deg"), sweep_output(sweep)
    fig = _figure()
    ax = fig.add_subplot()
    ax.plot(s["amplitude_deg"], s[o.peak], "o-", color="k", ms=4, label="head-roll sweep")
    _grid, refined = find_min_amplitude(s)
    ymin = float(s[o.peak].min())
    ax.axvline(refined, color="0.5", ls=":", lw=1)
    ax.annotate(
        f"minimum ≈ {refined:.1f}°", (refined, ymin), xytext=(8, 20), textcoords="offset points", fontsize=8
    )
    if fig5_summary is not None:
        amp_eq = {
            "compliant": -1.0,
            "vertical": 0.0,
            "resistant": 1.0,
        }
        roll_v = float(
            fig5_summary.loc[fig5_summary["condition"] == "compliant", "head_roll_amplitude_deg"].max()
        )
        for _, row in fig5_summary.iterrows():
            cond = str(row["condition"])
            a = float(row["head_roll_amplitude_deg"]) if cond == "gia" else amp_eq.get(cond, np.nan) * roll_v
            ax.plot([a], [row[o.peak]], "s", color=_COLOURS.get(cond), ms=7, label=f"{cond} (Fig. 5)")
    ax.set_xlabel("head-roll amplitude [deg]  (> 0 centripetal: toward the curve centre)")
    ax.set_ylabel(f"peak predicted {o.axis_label}")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title or f"Fig. 6: peak {o.name} against head-roll amplitude (6-DOF SVC)", fontsize=10)
    return fig


def _save(fig: Figure, path: Path) -> Path:
    meta = {"Creator": "msdata", "CreationDate": None} if path.suffix == ".pdf" else {"Software": "msdata"}
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=150, metadata=meta, format=path.suffix.lstrip("."))
    return path


def write_fig5(
    result: Fig5Result, out_dir: str | os.PathLike[str], *, stem: str | None = None
) -> dict[str, Path]:
    """Write Fig. 5 as ``<stem>.png``, ``<stem>.pdf``, the time course ``<stem>.csv`` and the summary
    ``<stem>_summary.csv`` (atomic writes; default stem ``fig5_slalom_msi``, ``fig5_slalom_misc`` for a
    MISC set). Returns the paths by kind (``png``, ``pdf``, ``csv``, ``summary_csv``)."""
    stem = stem or f"fig5_slalom_{result.output.quantity}"
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    fig = plot_fig5(result)
    paths = {"png": _save(fig, out / f"{stem}.png"), "pdf": _save(fig, out / f"{stem}.pdf")}
    paths["csv"] = atomic_write_text(
        out / f"{stem}.csv", result.time_course.to_csv(index=False, float_format="%.6g")
    )
    paths["summary_csv"] = atomic_write_text(
        out / f"{stem}_summary.csv", result.summary.to_csv(index=False, float_format="%.6g")
    )
    return paths


def write_fig6(
    sweep: pd.DataFrame,
    out_dir: str | os.PathLike[str],
    *,
    fig5_summary: pd.DataFrame | None = None,
    stem: str = "fig6_head_roll_sweep",
) -> dict[str, Path]:
    """Write Fig. 6 as ``<stem>.png``, ``<stem>.pdf`` and the sweep table ``<stem>.csv`` (atomic writes).
    Returns the paths by kind (``png``, ``pdf``, ``csv``)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    fig = plot_fig6(sweep, fig5_summary=fig5_summary)
    paths = {"png": _save(fig, out / f"{stem}.png"), "pdf": _save(fig, out / f"{stem}.pdf")}
    paths["csv"] = atomic_write_text(out / f"{stem}.csv", sweep.to_csv(index=False, float_format="%.6g"))
    return paths
