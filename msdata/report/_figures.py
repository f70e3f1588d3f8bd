"""Figures of the reports (also usable on their own, e.g. from ``pipelines/``).

Every function draws on matplotlib axes it is given (or creates) and returns the figure; labels carry
units and sign conventions.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "AY_LABEL",
    "HEAD_ROLL_LABEL",
    "ROLE_COLORS",
    "VEH_ROLL_LABEL",
    "plot_condition_timeseries",
    "plot_misc_ratings",
    "plot_msi_courses",
    "plot_param_comparison",
    "plot_role_comparison",
    "plot_roll_scatter",
    "plot_run_timeseries",
]

ROLE_COLORS = {"driver": "#1f77b4", "passenger": "#d62728"}
PARAM_STYLES = ("-", "--", ":", "-.")
AY_LABEL = "vehicle lateral acc. $a_y$ [m/s²]\n(+ = left)"
VEH_ROLL_LABEL = "vehicle roll $\\phi_v$ [deg]\n(+ = right side down)"
HEAD_ROLL_LABEL = "head roll $\\phi_h$ [deg]\n(earth vertical, + = right side down)"

METRIC_LABELS = {
    "rms_head_roll_deg": "RMS head roll angle [deg]\n(about the declared zero)",
    "rms_head_roll_demeaned_deg": "RMS head roll angle [deg]\n(about the run mean)",
    "corr_lat_acc_head_roll": "correlation r($a_y$, $\\phi_h$) [-]\n(+ = head rolls centrifugally)",
    "rms_lat_acc_m_s2": "RMS lateral acceleration [m/s²]",
}


MSI_LABELS = {
    "run_end": "predicted MSI at the end of the run [%]",
    "run_peak": "predicted MSI, peak after the run [%]",
    "drive_end": "predicted MSI at the end of the drive [%]",
    "drive_peak": "predicted MSI, peak after the drive [%]",
}


def metric_label(column: str) -> str:
    """Axis label with units for a metrics- or drives-table column (the MSI quantity named)."""
    from msdata.schema import parse_msi_column

    if column in METRIC_LABELS:
        return METRIC_LABELS[column]
    parsed = parse_msi_column(column)
    if parsed and parsed[0] in MSI_LABELS:
        return f"{MSI_LABELS[parsed[0]]}\n({parsed[1]})"
    return column


def _params_of(column: str) -> str:
    from msdata.schema import parse_msi_column

    parsed = parse_msi_column(column)
    return parsed[1] if parsed else column


def _participant_means(metrics: pd.DataFrame, value: str) -> pd.DataFrame:
    return metrics.groupby(["condition", "role", "participant"], sort=True)[value].mean().reset_index()


def plot_role_comparison(
    metrics: pd.DataFrame,
    value: str,
    *,
    conditions: Sequence[str] | None = None,
    axes: Sequence[Axes] | None = None,
    title: str | None = None,
) -> Figure:
    """Paper Figs. 10–12: mean ± SD by role per condition, with each participant's mean over runs
    as a point and a line joining the same participant's two roles."""
    import matplotlib.pyplot as plt

    conds = list(conditions) if conditions else sorted(metrics["condition"].unique())
    if axes is None:
        _, axs = plt.subplots(1, len(conds), figsize=(7.5, 3.6), sharey=True, squeeze=False)
        axes = list(axs[0])
    fig: Any = axes[0].figure
    pm = _participant_means(metrics, value)
    roles = ["driver", "passenger"]
    for ax, cond in zip(axes, conds, strict=False):
        sub = pm[pm["condition"] == cond]
        for i, role in enumerate(roles):
            v = sub.loc[sub["role"] == role, value].to_numpy(dtype=float)
            v = v[np.isfinite(v)]
            if v.size:
                ax.bar(
                    i,
                    v.mean(),
                    yerr=v.std(ddof=1) if v.size > 1 else 0.0,
                    capsize=4,
                    color=ROLE_COLORS[role],
                    alpha=0.35,
                    edgecolor=ROLE_COLORS[role],
                )
        wide = sub.pivot_table(index="participant", columns="role", values=value)
        for pid, row in wide.iterrows():
            ys = [row.get(r, np.nan) for r in roles]
            ax.plot([0, 1], ys, color="0.5", lw=0.8, zorder=2)
            for i, r in enumerate(roles):
                ax.scatter(i, ys[i], color=ROLE_COLORS[r], s=18, zorder=3)
            ax.annotate(str(pid), (1.04, ys[1]), fontsize=6, color="0.4", va="center")
        ax.set_xticks([0, 1], roles)
        ax.set_title(f"{cond}")
        ax.axhline(0, color="0.8", lw=0.6, zorder=1)
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel(metric_label(value))
    if title:
        fig.suptitle(title, fontsize=10)
    fig.subplots_adjust(left=0.14, right=0.95, bottom=0.1, top=0.84, wspace=0.15)
    return fig


def plot_param_comparison(
    metrics: pd.DataFrame,
    columns: Sequence[str],
    *,
    role: str = "driver",
    conditions: Sequence[str] | None = None,
    title: str | None = None,
) -> Figure:
    """Predicted MSI of one role under several parameter sets, per condition (paper §4.2.3)."""
    import matplotlib.pyplot as plt

    conds = list(conditions) if conditions else sorted(metrics["condition"].unique())
    fig, axs = plt.subplots(1, len(conds), figsize=(7.5, 3.4), sharey=True, squeeze=False)
    sub = metrics[metrics["role"] == role]
    for ax, cond in zip(axs[0], conds, strict=False):
        s = sub[sub["condition"] == cond].groupby("participant")[list(columns)].mean()
        for i, c in enumerate(columns):
            v = s[c].to_numpy(dtype=float)
            ok = v[np.isfinite(v)]
            if ok.size:
                ax.bar(
                    i,
                    ok.mean(),
                    yerr=ok.std(ddof=1) if ok.size > 1 else 0,
                    capsize=4,
                    color=ROLE_COLORS.get(role, "0.5"),
                    alpha=0.25 + 0.3 * i,
                )
        for _, row in s.iterrows():
            ax.plot(range(len(columns)), row.to_numpy(dtype=float), color="0.5", lw=0.8, marker="o", ms=3)
        ax.set_xticks(range(len(columns)), [_params_of(c) for c in columns], fontsize=7)
        ax.set_title(cond)
        ax.grid(axis="y", alpha=0.3)
    axs[0][0].set_ylabel(metric_label(columns[0]).split("\n")[0] + f"\n({role}s)")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.subplots_adjust(left=0.12, right=0.97, bottom=0.12, top=0.84, wspace=0.12)
    return fig


def plot_run_timeseries(
    as_driver: pd.DataFrame | None,
    as_passenger: pd.DataFrame | None,
    *,
    title: str = "",
) -> Figure:
    """One run of one participant: vehicle a_y, vehicle roll and the participant's head roll, as
    driver and as passenger, on a shared time axis (s since the run start)."""
    import matplotlib.pyplot as plt

    fig, axs = plt.subplots(3, 1, figsize=(8.27, 7.0), sharex=True)
    for label, sig in (("as driver", as_driver), ("as passenger", as_passenger)):
        if sig is None:
            continue
        role = "driver" if label == "as driver" else "passenger"
        c = ROLE_COLORS[role]
        t = sig["t_run_s"].to_numpy()
        axs[0].plot(t, sig["vehicle_acc_y_m_s2"], color=c, lw=1.0, label=f"drive {label}")
        axs[1].plot(t, sig["vehicle_roll_deg"], color=c, lw=1.0, label=f"drive {label}")
        axs[2].plot(t, sig["head_roll_deg"], color=c, lw=1.2, label=f"head {label}")
    for ax, lab in zip(axs, (AY_LABEL, VEH_ROLL_LABEL, HEAD_ROLL_LABEL), strict=True):
        ax.set_ylabel(lab, fontsize=8)
        ax.axhline(0, color="0.8", lw=0.6)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    axs[-1].set_xlabel("time since run start [s]")
    fig.suptitle(title, fontsize=10)
    fig.subplots_adjust(left=0.16, right=0.97, bottom=0.07, top=0.93, hspace=0.12)
    return fig


def plot_condition_timeseries(
    runs: Sequence[tuple[int, pd.DataFrame | None, pd.DataFrame | None]], *, title: str = ""
) -> Figure:
    """Every run of one condition for one participant, a column per run: vehicle a_y, vehicle roll
    and the participant's head roll, as driver and as passenger (time since the run start)."""
    import matplotlib.pyplot as plt

    ncol = max(len(runs), 1)
    fig, axs = plt.subplots(3, ncol, figsize=(11.69, 8.27), sharex="col", sharey="row", squeeze=False)
    labels = (AY_LABEL, VEH_ROLL_LABEL, HEAD_ROLL_LABEL)
    columns = ("vehicle_acc_y_m_s2", "vehicle_roll_deg", "head_roll_deg")
    for j, (run, as_driver, as_passenger) in enumerate(runs):
        for role, sig in (("driver", as_driver), ("passenger", as_passenger)):
            if sig is None:
                continue
            t = sig["t_run_s"].to_numpy()
            for i, col in enumerate(columns):
                who = "head" if i == 2 else "drive"
                axs[i][j].plot(
                    t, sig[col].to_numpy(), color=ROLE_COLORS[role], lw=1.0, label=f"{who} as {role}"
                )
        axs[0][j].set_title(f"run {run}")
        axs[2][j].set_xlabel("time since run start [s]")
        for i in range(3):
            axs[i][j].axhline(0, color="0.8", lw=0.6)
            axs[i][j].grid(alpha=0.3)
    for i, lab in enumerate(labels):
        axs[i][0].set_ylabel(lab, fontsize=8)
        axs[i][0].legend(fontsize=7, loc="upper right")
    fig.suptitle(title, fontsize=10)
    fig.subplots_adjust(left=0.1, right=0.98, bottom=0.08, top=0.91, hspace=0.1, wspace=0.06)
    return fig


def plot_roll_scatter(
    signals: Mapping[tuple[str, str], Sequence[pd.DataFrame]], *, title: str = ""
) -> Figure:
    """Head roll vs vehicle lateral acceleration per (condition, role), all runs pooled, with
    Pearson's r (computed with SciPy on the plotted samples)."""
    import matplotlib.pyplot as plt
    from scipy.stats import pearsonr

    keys = sorted(signals)
    conds = sorted({k[0] for k in keys})
    fig, axs = plt.subplots(
        len(conds), 2, figsize=(8.27, 3.4 * max(len(conds), 1)), squeeze=False, sharex=True, sharey=True
    )
    for i, cond in enumerate(conds):
        for j, role in enumerate(("driver", "passenger")):
            ax = axs[i][j]
            frames = signals.get((cond, role), [])
            if not frames:
                ax.set_axis_off()
                continue
            ay = np.concatenate([f["vehicle_acc_y_m_s2"].to_numpy(dtype=float) for f in frames])
            ph = np.concatenate([f["head_roll_deg"].to_numpy(dtype=float) for f in frames])
            ok = np.isfinite(ay) & np.isfinite(ph)
            ax.scatter(ay[ok], ph[ok], s=2, alpha=0.3, color=ROLE_COLORS[role], rasterized=True)
            r = pearsonr(ay[ok], ph[ok]).statistic if ok.sum() > 2 else float("nan")
            ax.set_title(f"{cond}, {role}: r = {r:.2f} (n = {int(ok.sum())} samples)", fontsize=9)
            ax.axhline(0, color="0.8", lw=0.6)
            ax.axvline(0, color="0.8", lw=0.6)
            ax.grid(alpha=0.3)
            if i == len(conds) - 1:
                ax.set_xlabel(AY_LABEL.replace("\n", " "), fontsize=8)
            if j == 0:
                ax.set_ylabel(HEAD_ROLL_LABEL, fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.subplots_adjust(left=0.14, right=0.97, bottom=0.08, top=0.92, hspace=0.25, wspace=0.15)
    return fig


def msi_signal_column(params: str) -> str:
    """The MSI time-course column of a signals table."""
    from msdata.schema import msi_column

    return msi_column("signal", params)


def plot_msi_courses(
    signals: Mapping[tuple[str, str], Sequence[tuple[int, pd.DataFrame]]],
    params: Sequence[str],
    *,
    title: str = "",
) -> Figure:
    """The SVC MSI time course of every run per (condition, role), one line style per parameter
    set."""
    import matplotlib.pyplot as plt

    keys = sorted(signals)
    conds = sorted({k[0] for k in keys})
    fig, axs = plt.subplots(
        len(conds), 2, figsize=(8.27, 3.4 * max(len(conds), 1)), squeeze=False, sharex=True
    )
    for i, cond in enumerate(conds):
        for j, role in enumerate(("driver", "passenger")):
            ax = axs[i][j]
            runs = signals.get((cond, role), [])
            if not runs:
                ax.set_axis_off()
                continue
            for k, p in enumerate(params):
                col = msi_signal_column(p)
                for n, (run, sig) in enumerate(runs):
                    if col not in sig:
                        continue
                    ax.plot(
                        sig["t_run_s"],
                        sig[col],
                        PARAM_STYLES[k % len(PARAM_STYLES)],
                        color=ROLE_COLORS[role],
                        alpha=0.4 + 0.6 * (n + 1) / len(runs),
                        lw=1.0,
                        label=f"{p}, run {run}",
                    )
            ax.set_title(f"{cond}, {role}", fontsize=9)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=6, loc="upper left")
            if j == 0:
                ax.set_ylabel("predicted MSI [%]")
            if i == len(conds) - 1:
                ax.set_xlabel("time since run start [s]")
    fig.suptitle(title, fontsize=10)
    fig.subplots_adjust(left=0.14, right=0.97, bottom=0.08, top=0.92, hspace=0.25, wspace=0.15)
    return fig


def plot_misc_ratings(
    panels: Sequence[tuple[str, str, pd.DataFrame | None, pd.DataFrame, pd.DataFrame | None]],
    misc_set: str | None,
    *,
    title: str = "",
) -> Figure:
    """Rated against predicted MISC over time, one panel per drive: the participant's ratings (dots), the
    MISC the published set predicts (``misc__<set>`` of the drive's signals, dashed) and, after a
    personal fit, the personal model (solid), against the time since the drive's start (the drive's
    end marked). ``panels``: (drive, role, drive signals or None, that drive × role's ratings, the
    personal course or None)."""
    import matplotlib.pyplot as plt

    from msdata.schema import msi_column

    n = max(len(panels), 1)
    ncol = 2 if n > 1 else 1
    nrow = (n + ncol - 1) // ncol
    fig, axs = plt.subplots(nrow, ncol, figsize=(8.27, min(2.6 * nrow + 0.8, 11.0)), squeeze=False)
    for ax in axs.flat[len(panels) :]:
        ax.set_axis_off()
    for ax, (drive, role, sig, rated, course) in zip(axs.flat, panels, strict=False):
        colour = ROLE_COLORS.get(role, "k")
        last = float(np.nanmax(rated["t_drive_s"])) if len(rated) else 60.0
        parts = []
        if sig is not None and misc_set is not None and msi_column("misc_signal", misc_set) in sig:
            keep = sig["t_run_s"] <= last + 60.0
            ax.plot(sig.loc[keep, "t_run_s"], sig.loc[keep, msi_column("misc_signal", misc_set)], "--",
                    color="0.45", lw=1.0, label=f"{misc_set}")  # fmt: skip
            motion = sig[sig["phase"] == "motion"]
            if len(motion):
                ax.axvline(float(motion["t_run_s"].iloc[-1]), color="0.8", lw=0.8)
            col = msi_column("misc_at_rating", misc_set)
            if col in rated:
                parts.append(f"{misc_set} {_rmse(rated[col], rated['misc_rating']):.2f}")
        if course is not None and len(course):
            ax.plot(
                course["t_drive_s"],
                course["misc_personal"],
                "-",
                color=colour,
                lw=1.3,
                label="personal model",
            )
            if "misc_personal" in rated:
                parts.append(f"personal {_rmse(rated['misc_personal'], rated['misc_rating']):.2f}")
        ax.plot(rated["t_drive_s"], rated["misc_rating"], "o", color="k", ms=3.5, label="rated")
        ax.set_title(f"{drive}, {role}" + (f": RMSE {', '.join(parts)}" if parts else ""), fontsize=8)
        ax.set_ylim(-0.3, 10.3)
        ax.grid(alpha=0.3)
        ax.set_xlabel("time since the drive's start [s] (line: end of the drive)", fontsize=7)
        ax.set_ylabel("MISC (0–10)", fontsize=7)
        ax.legend(fontsize=6, loc="upper right")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    return fig


def _rmse(pred: pd.Series, rated: pd.Series) -> float:
    d = (pred - rated).to_numpy(dtype=np.float64)
    d = d[np.isfinite(d)]
    return float(np.sqrt(np.mean(d**2))) if d.size else float("nan")
