"""Figures of the reports (also usable on their own, e.g. from ``pipelines/``).

Every function draws on the matplotlib axes it is given (or creates a figure) and returns the figure;
labels carry units, frames and sign conventions. Lines are drawn with at most a few hundred points per
panel (:func:`msdata.report._layout.decimate`): the page cannot show more, and fewer points keep the
PDFs small and fast to write.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from msdata.report._layout import decimate, fit, spread_labels
from msdata.report._pdf import conditions_of
from msdata.schema import (
    CORR_LAT_ACC_HEAD_ROLL,
    HEAD_ROLL_DEG,
    MISC_PERSONAL,
    MISC_RATING,
    RMS_HEAD_ROLL_DEG,
    RMS_HEAD_ROLL_DEMEANED_DEG,
    RMS_LAT_ACC_M_S2,
    T_DRIVE_S,
    T_RUN_S,
    VEHICLE_ACC_Y_M_S2,
    VEHICLE_ROLL_DEG,
    msi_column,
    parse_msi_column,
)

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "AY_LABEL",
    "HEAD_ROLL_LABEL",
    "ITEM_STYLES",
    "PARAM_COLORS",
    "PARAM_COLOR_NAMES",
    "ROLE_COLORS",
    "VEH_ROLL_LABEL",
    "metric_label",
    "plot_condition_timeseries",
    "plot_misc_ratings",
    "plot_msi_courses",
    "plot_param_comparison",
    "plot_role_comparison",
    "plot_roll_scatter",
]

ROLES = ("driver", "passenger")
ROLE_COLORS = {"driver": "#1f77b4", "passenger": "#d62728"}
PARAM_COLORS = ("#222222", "#e69f00", "#009e73", "#cc79a7", "#56b4e9", "#8c564b")
"""One colour per parameter set in the MSI courses (not blue or red: those are the roles)."""
PARAM_COLOR_NAMES = ("black", "orange", "green", "purple", "sky blue", "brown")
ITEM_STYLES = ("-", "--", ":", "-.")
"""One line style per exposure (or drive) drawn in the same panel."""
AY_LABEL = "vehicle lateral acc. a_y [m/s²]\n(vehicle axes, + = left)"
VEH_ROLL_LABEL = "vehicle roll [deg]\n(+ = right side down)"
HEAD_ROLL_LABEL = "head roll [deg]\n(earth vertical, + = right side down)"
MAX_LABELLED = 16  # more participants than this: no name labels (they would not fit), said in the caption

METRIC_LABELS = {
    RMS_HEAD_ROLL_DEG: "RMS head roll [deg]\n(about the declared zero)",
    RMS_HEAD_ROLL_DEMEANED_DEG: "RMS head roll [deg]\n(about the run mean)",
    CORR_LAT_ACC_HEAD_ROLL: "r(a_y, head roll) [-]\n(+ = head rolls centrifugally)",
    RMS_LAT_ACC_M_S2: "RMS lateral acc. [m/s²]",
}

MSI_LABELS = {
    "run_end": "run MSI at the run's end [%]",
    "run_peak": "run MSI peak (run, then rest) [%]",
    "drive_end": "drive MSI at the drive's end [%]",
    "drive_peak": "drive MSI peak (drive, then rest) [%]",
    "exposure_end": "exposure MSI at its last recorded sample [%]",
    "exposure_peak": "exposure MSI peak (all recordings, then rest) [%]",
    "slalom_end": "slalom MSI at the exposure's last sample [%]",
    "slalom_peak": "slalom MSI peak (runs only, then rest) [%]",
}


def metric_label(column: str) -> str:
    """Axis label with units for a metrics- or drives-table column; an MSI column is named in full
    (quantity and parameter set, as the statistics table's ``metric`` column spells it)."""
    if column in METRIC_LABELS:
        return METRIC_LABELS[column]
    parsed = parse_msi_column(column)
    if parsed and parsed[0] in MSI_LABELS:
        return f"{MSI_LABELS[parsed[0]]}\n{column}"
    return column


def _panel_title(ax: Axes, text: str, fontsize: float = 8) -> str:
    """``text`` wrapped to the width of ``ax``."""
    width_in = ax.get_position().width * float(ax.get_figure(root=True).get_figwidth())  # type: ignore[union-attr]
    return fit(text, width_in, fontsize)


def _params_of(column: str) -> str:
    parsed = parse_msi_column(column)
    return parsed[1] if parsed else column


def _participant_means(table: pd.DataFrame, value: str) -> pd.DataFrame:
    return table.groupby(["condition", "role", "participant"], sort=True)[value].mean().reset_index()


def _row_axes(n: int, axes: Sequence[Axes] | None, figsize: tuple[float, float]) -> list[Axes]:
    import matplotlib.pyplot as plt

    if axes is not None:
        return list(axes)
    _, axs = plt.subplots(1, max(n, 1), figsize=figsize, sharey=True, squeeze=False)
    return list(axs[0])


def _left_labels(axes: Sequence[Axes], label: str) -> None:
    """The y label and tick labels on the first panel of each row only (the rows share the y axis)."""
    x0 = min(ax.get_position().x0 for ax in axes)
    for ax in axes:
        if abs(ax.get_position().x0 - x0) < 1e-6:
            ax.set_ylabel(label)
        else:
            ax.tick_params(labelleft=False)


def _bar(ax: Axes, x: float, values: np.ndarray, color: str, alpha: float = 0.35) -> None:
    """Mean ± SD (ddof = 1) of the finite ``values`` as a bar with an error bar."""
    v = values[np.isfinite(values)]
    if v.size:
        sd = float(v.std(ddof=1)) if v.size > 1 else 0.0
        ax.bar(x, float(v.mean()), yerr=sd, capsize=4, color=color, alpha=alpha, edgecolor=color, width=0.6)


def plot_role_comparison(
    metrics: pd.DataFrame,
    value: str,
    *,
    conditions: Sequence[str] | None = None,
    axes: Sequence[Axes] | None = None,
    title: str | None = None,
) -> Figure:
    """Paper Figs. 10–12: per condition, a bar per role (mean ± SD over participants) and each
    participant's value (mean over their runs or drives) as a point, a line joining the same
    participant's two roles, labels spread so that they never overlap. All panels share the y axis."""
    conds = list(conditions) if conditions else conditions_of(metrics)
    axes = _row_axes(len(conds), axes, (7.5, 3.6))
    fig: Any = axes[0].figure
    pm = _participant_means(metrics, value)
    label_names = pm["participant"].nunique() <= MAX_LABELLED
    to_label: list[tuple[Axes, list[str], list[float]]] = []
    for ax, cond in zip(axes, conds, strict=False):
        sub = pm[pm["condition"] == cond]
        for i, role in enumerate(ROLES):
            _bar(ax, i, sub.loc[sub["role"] == role, value].to_numpy(dtype=float), ROLE_COLORS[role])
        wide = sub.pivot_table(index="participant", columns="role", values=value, dropna=False)
        wide = wide.reindex(columns=list(ROLES))
        ys = wide.to_numpy(dtype=float)
        if len(wide):
            ax.plot([0, 1], ys.T, color="0.55", lw=0.7, zorder=2)
            for i, role in enumerate(ROLES):
                ax.plot(np.full(len(wide), i), ys[:, i], "o", color=ROLE_COLORS[role], ms=3.5, zorder=3)
        ax.set_xticks([0, 1], list(ROLES))
        ax.set_xlim(-0.6, 1.9)
        ax.set_title(_panel_title(ax, str(cond), 9), fontsize=9)
        ax.axhline(0, color="0.8", lw=0.6, zorder=1)
        ax.grid(axis="y", alpha=0.3)
        ax.locator_params(axis="y", nbins=5)
        ax.margins(y=0.1)
        to_label.append((ax, wide.index.astype(str).tolist(), list(ys[:, 1]) if len(wide) else []))
    _left_labels(axes, metric_label(value))
    if label_names:  # after every panel is drawn, so that the shared y limits are final
        for ax, names, right in to_label:
            spread_labels(ax, 1.0, right, names)
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


def plot_param_comparison(
    metrics: pd.DataFrame,
    columns: Sequence[str],
    *,
    role: str = "driver",
    conditions: Sequence[str] | None = None,
    axes: Sequence[Axes] | None = None,
    title: str | None = None,
) -> Figure:
    """Predicted MSI of one role under several parameter sets, per condition (paper §4.2.3): a bar per
    set (mean ± SD over participants), each participant's values as points joined by a line."""
    conds = list(conditions) if conditions else conditions_of(metrics)
    axes = _row_axes(len(conds), axes, (7.5, 3.4))
    fig: Any = axes[0].figure
    sub = metrics[metrics["role"] == role]
    for ax, cond in zip(axes, conds, strict=False):
        s = sub[sub["condition"] == cond].groupby("participant")[list(columns)].mean()
        for i, c in enumerate(columns):
            _bar(ax, i, s[c].to_numpy(dtype=float), ROLE_COLORS.get(role, "0.5"), alpha=0.2 + 0.3 * i)
        if len(s):
            ax.plot(range(len(columns)), s.to_numpy(dtype=float).T, color="0.55", lw=0.7, marker="o", ms=3)
        ax.set_xticks(range(len(columns)), [_params_of(c) for c in columns], fontsize=7)
        ax.set_title(_panel_title(ax, str(cond), 9), fontsize=9)
        ax.grid(axis="y", alpha=0.3)
        ax.locator_params(axis="y", nbins=5)
    _left_labels(axes, metric_label(columns[0]).split("\n")[0] + f"\n({role}s; set on the x axis)")
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


TS_COLUMNS = (VEHICLE_ACC_Y_M_S2, VEHICLE_ROLL_DEG, HEAD_ROLL_DEG)
TS_LABELS = (AY_LABEL, VEH_ROLL_LABEL, HEAD_ROLL_LABEL)


def plot_condition_timeseries(
    runs: Sequence[tuple[int, pd.DataFrame | None, pd.DataFrame | None]],
    axes: Sequence[Sequence[Axes]],
) -> None:
    """Runs of one condition for one participant, a row per run and a column per quantity: vehicle
    a_y, vehicle roll and the participant's head roll, as driver and as passenger (time since the
    run start). ``axes`` is ``len(runs)`` rows × 3."""
    for row, (run, as_driver, as_passenger) in zip(axes, runs, strict=False):
        for role, sig in (("driver", as_driver), ("passenger", as_passenger)):
            if sig is None:
                continue
            cut = decimate(len(sig), 700)
            t = sig[T_RUN_S].to_numpy()[cut]
            for ax, col in zip(row, TS_COLUMNS, strict=True):
                ax.plot(t, sig[col].to_numpy()[cut], color=ROLE_COLORS[role], lw=0.8)
        for ax in row:  # a zero line, no grid: fewer artists on a page of nine panels
            ax.axhline(0, color="0.75", lw=0.5)
            ax.locator_params(nbins=4)
        row[0].text(
            -0.42, 0.5, f"run {run}", transform=row[0].transAxes, rotation=90, va="center", fontsize=9
        )
        row[1].set_xlabel("time since run start [s]", fontsize=7, labelpad=1)
    for ax, lab in zip(axes[0], TS_LABELS, strict=True):
        ax.set_title(lab, fontsize=7.5)


def plot_roll_scatter(
    signals: Mapping[tuple[str, str], Sequence[pd.DataFrame]],
    axes: Sequence[Sequence[Axes]],
    conditions: Sequence[str],
) -> None:
    """Head roll vs vehicle lateral acceleration per (condition, role), all runs pooled, with
    Pearson's r over every sample; the samples joined in time order (at most 1500 a panel).
    ``axes``: a row per condition, a column per role."""
    for i, cond in enumerate(conditions):
        for j, role in enumerate(ROLES):
            ax = axes[i][j]
            frames = signals.get((cond, role), [])
            ax.axhline(0, color="0.75", lw=0.5)
            ax.axvline(0, color="0.75", lw=0.5)
            ax.set_xlabel("a_y [m/s²] (+ = left)", fontsize=7, labelpad=1)
            if j == 0:
                ax.set_ylabel("head roll [deg]\n(+ = right side down)", fontsize=7)
            else:  # the y axis is shared: its tick labels on the left column only
                ax.tick_params(labelleft=False)
            if not frames:
                ax.set_title(_panel_title(ax, f"{cond}, as {role}: no run in this role"), fontsize=8)
                continue
            gap = np.array([np.nan])  # no line from one run's end to the next run's start
            ay = np.concatenate([np.r_[f[VEHICLE_ACC_Y_M_S2].to_numpy(dtype=float), gap] for f in frames])
            ph = np.concatenate([np.r_[f[HEAD_ROLL_DEG].to_numpy(dtype=float), gap] for f in frames])
            ok = np.isfinite(ay) & np.isfinite(ph)
            r = float(np.corrcoef(ay[ok], ph[ok])[0, 1]) if ok.sum() > 2 else float("nan")
            cut = decimate(len(ay), 1500)
            # the samples joined in time order: one path (a marker per sample would be thousands of
            # PDF objects), and the loop shows the phase between a_y and head roll
            keep = np.zeros(len(ay), bool)
            keep[cut] = True
            keep |= ~ok  # every gap stays a gap
            ax.plot(ay[keep], ph[keep], "-", lw=0.35, alpha=0.7, color=ROLE_COLORS[role])
            ax.set_title(
                _panel_title(ax, f"{cond}, as {role}: r = {r:.2f} ({int(ok.sum())} samples)"), fontsize=8
            )


def plot_msi_courses(
    courses: Mapping[tuple[str, str], Sequence[tuple[str, pd.DataFrame, dict[str, tuple[float, float]]]]],
    params: Sequence[str],
    axes: Sequence[Sequence[Axes]],
    conditions: Sequence[str],
) -> None:
    """The MSI time course per (condition, role): the model from the exposure's first sample through
    its recordings and the rest after it, one colour per parameter set (a driver-gain set on the
    driver's panels only: :func:`msdata.svc.params.models_role`), the peak marked (from the drives
    table: ``peaks[set] = (peak %, time s)``). Every panel shares the y axis. ``axes``: a row per
    condition, a column per role."""
    from msdata.svc.params import models_role

    for i, cond in enumerate(conditions):
        for j, role in enumerate(ROLES):
            ax = axes[i][j]
            ax.grid(axis="y", alpha=0.3)
            ax.set_xlabel("time since the exposure's first sample [min]", fontsize=7, labelpad=1)
            if j == 0:
                ax.set_ylabel("MSI time course [%]\n(recordings, then rest)", fontsize=7)
            else:
                ax.tick_params(labelleft=False)
            items = courses.get((cond, role), [])
            if not items:
                ax.set_title(_panel_title(ax, f"{cond}, as {role}: no drive in this role"), fontsize=8)
                continue
            handles: list[Any] = []
            sets = {p: models_role(p, role) for p in params}
            ends = [
                _msi_course(ax, sig, peaks, sets, ITEM_STYLES[k % len(ITEM_STYLES)], handles)
                for k, (_, sig, peaks) in enumerate(items)
            ]
            for e in ends:
                ax.axvline(e, color="0.6", lw=0.6, ls=":")
            if handles:  # the peaks in a legend: labels at close markers would overlap
                ax.legend(handles=handles, loc="best", fontsize=6, frameon=False, handlelength=2.2)
            ax.set_title(_panel_title(ax, f"{cond}, as {role}"), fontsize=8)


def _msi_course(
    ax: Axes,
    sig: pd.DataFrame,
    peaks: Mapping[str, tuple[float, float]],
    params: Mapping[str, bool],
    style: str,
    handles: list[Any],
) -> float:
    """One exposure's MSI course (motion at most 300 points, the rest every second, then at most 600 in
    all) per parameter set shown (``params``: set → shown; every set keeps its colour), ``style`` for
    the exposure, its peaks marked and their legend entries appended to ``handles``; returns the end of
    the motion, min after the start."""
    t = sig["t_s"].to_numpy(dtype=float)
    t0 = t[0]
    motion = (sig["phase"] == "motion").to_numpy() if "phase" in sig else np.ones(len(t), bool)
    idx = np.r_[np.flatnonzero(motion)[decimate(int(motion.sum()), 300)], np.flatnonzero(~motion)]
    idx = idx[decimate(len(idx), 600)]
    for k, (p, shown) in enumerate(params.items()):
        col = msi_column("signal", p)
        if not shown or col not in sig:
            continue
        color = PARAM_COLORS[k % len(PARAM_COLORS)]
        (line,) = ax.plot(
            (t[idx] - t0) / 60.0, sig[col].to_numpy(dtype=float)[idx], style, color=color, lw=0.9
        )
        pk, tp = peaks.get(p, (np.nan, np.nan))
        if np.isfinite(pk):
            ax.plot([(tp - t0) / 60.0], [pk], "v", color=color, ms=4)
            line.set_label(f"{p}: peak {pk:#.3g} %")
            handles.append(line)
    return float((t[motion][-1] - t0) / 60.0) if motion.any() else float("nan")


def plot_misc_ratings(
    panels: Sequence[tuple[str, str, pd.DataFrame | None, pd.DataFrame, pd.DataFrame | None]],
    misc_set: str | None,
    axes: Sequence[Axes],
) -> None:
    """Rated against predicted MISC over time, one panel per drive × role: the participant's ratings
    (dots), the MISC the published set predicts (``misc__<set>`` of the drive's signals, dashed) and,
    after a personal fit, the personal model (solid), against the minutes since the drive's start (the
    end of the drive dotted); each panel's title gives the RMSE of both against the ratings. ``panels``:
    (drive, role, drive signals or None, that drive × role's ratings, the personal course or None)."""
    for ax, (drive, role, sig, rated, course) in zip(axes, panels, strict=False):
        colour = ROLE_COLORS.get(role, "k")
        last = float(np.nanmax(rated[T_DRIVE_S])) if len(rated) else 60.0
        parts = []
        if sig is not None and misc_set is not None and msi_column("misc_signal", misc_set) in sig:
            keep = (sig[T_RUN_S] <= last + 60.0).to_numpy()
            idx = np.flatnonzero(keep)[decimate(int(keep.sum()), 600)]
            t = sig[T_RUN_S].to_numpy(dtype=float)[idx] / 60.0
            ax.plot(t, sig[msi_column("misc_signal", misc_set)].to_numpy(dtype=float)[idx], "--",
                    color="0.45", lw=0.9)  # fmt: skip
            motion = sig[sig["phase"] == "motion"] if "phase" in sig else sig
            if len(motion):
                ax.axvline(float(motion[T_RUN_S].iloc[-1]) / 60.0, color="0.6", lw=0.6, ls=":")
            col = msi_column("misc_at_rating", misc_set)
            if col in rated:
                parts.append(f"{misc_set} {_rmse(rated[col], rated[MISC_RATING]):.2f}")
        if course is not None and len(course):
            ax.plot(course[T_DRIVE_S].to_numpy(dtype=float) / 60.0, course[MISC_PERSONAL], "-",
                    color=colour, lw=1.1)  # fmt: skip
            if MISC_PERSONAL in rated:
                parts.append(f"personal {_rmse(rated[MISC_PERSONAL], rated[MISC_RATING]):.2f}")
        ax.plot(rated[T_DRIVE_S].to_numpy(dtype=float) / 60.0, rated[MISC_RATING], "o", color="k", ms=3)
        rmse = f": RMSE {', '.join(parts)}" if parts else ""
        ax.set_title(_panel_title(ax, f"{drive}, as {role}{rmse}"), fontsize=8)
        ax.set_ylim(-0.3, 10.3)
        ax.grid(axis="y", alpha=0.3)
        ax.set_xlabel("time since the drive's start [min]", fontsize=7, labelpad=1)
    _left_labels(axes[: len(panels)], "MISC rating (0-10)")  # the panels share the MISC scale
    for ax in axes[: len(panels)]:
        ax.yaxis.label.set_fontsize(7)
    for ax in axes[len(panels) :]:
        ax.set_axis_off()


def _rmse(pred: pd.Series, rated: pd.Series) -> float:
    d = (pred - rated).to_numpy(dtype=np.float64)
    d = d[np.isfinite(d)]
    return float(np.sqrt(np.mean(d**2))) if d.size else float("nan")
