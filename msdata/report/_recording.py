"""The figure of ``msdata plot``: a recording over time, with its runs and still periods shaded."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from msdata.findings import Code
from msdata.report._figures import ROLE_COLORS
from msdata.report._layout import caption, decimate, figure_page, grid_axes
from msdata.schema import (
    VEHICLE_ACC_Y_M_S2,
    VEHICLE_ROLL_DEG,
    VEHICLE_SPEED_M_S,
    VEHICLE_YAW_RATE_DEG_S,
    overview_head_roll_column,
)

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from msdata.pipeline.overview import DriveOverview

__all__ = [
    "PANELS",
    "QUANTITY_PANELS",
    "QUIET_FOR_A_RECORDING",
    "missing_panels",
    "missing_reasons",
    "plot_recording",
    "write_recording_figure",
]

RUN_COLOR = "#ffb347"
STILL_COLOR = "0.82"
HEAD_ROLL_PANEL = "head roll"
"""The panel of the roles' head rolls (one line per role, in its colour)."""
PANELS = ("a_y", "yaw rate", "speed", "vehicle roll", HEAD_ROLL_PANEL)
"""Every panel the figure can have, in page order (``msdata plot --panels`` chooses among them)."""


QUANTITY_PANELS: dict[str, tuple[str, ...]] = {
    "acc": ("a_y",),
    "gyr": ("yaw rate",),
    "orientation": ("vehicle roll",),
    "speed": ("speed",),
}
"""The panels each quantity of a vehicle IMU stream gives (``"speed"``: a speed channel or velocities)."""
_WHY_ABSENT = {
    "yaw rate": "no stream gives a rotation rate (gyr)",
    "speed": "no stream gives a speed (an extra named like 'speed', or velocities)",
    HEAD_ROLL_PANEL: "no head sensor (a recording is plotted as the vehicle IMU alone)",
}
_VEHICLE_FAILED, _EARTH = Code.VEHICLE_FRAMES_FAILED, Code.EARTH_AXES_NOT_ROTATED
_PANEL_CODES: dict[str, tuple[Code, ...]] = {
    "a_y": (_EARTH, Code.MOUNTING_NOT_APPLIED, _VEHICLE_FAILED, Code.FRAMES_FAILED),
    "yaw rate": (_EARTH, _VEHICLE_FAILED, Code.FRAMES_FAILED),
    "vehicle roll": (
        Code.NO_ORIENTATION,
        Code.VEHICLE_ORIENTATION,
        _VEHICLE_FAILED,
        _EARTH,
        Code.FRAMES_FAILED,
    ),
    HEAD_ROLL_PANEL: (
        Code.NO_HEAD_ORIENTATION,
        Code.HEAD_FRAMES_FAILED,
        Code.HEAD_COVERAGE,
        Code.FRAMES_FAILED,
    ),
    "speed": (Code.FRAMES_FAILED,),
}
"""The findings that leave each panel empty."""
QUIET_FOR_A_RECORDING = (Code.RUNS_MISSING, Code.RUN_NOT_FOUND)
"""Findings not worth showing for a single recording: it is given 99 runs to find, which is not a problem."""


def _head_roll_roles() -> dict[str, str]:
    """Each role's head-roll column of a drive overview (:func:`msdata.schema.overview_head_roll_column`)
    → the role, in :data:`msdata.session.ROLES` order."""
    from msdata.session import ROLES

    return {overview_head_roll_column(r): r for r in ROLES}


def _candidates(signals: pd.DataFrame) -> list[tuple[str, list[str], str]]:
    """(panel name, columns, y label) of every panel the figure can have, in page order."""
    heads = [c for c in _head_roll_roles() if c in signals]
    return [
        ("a_y", [VEHICLE_ACC_Y_M_S2], "lateral acc. a_y [m/s²]\n(vehicle axes, + = left)"),
        ("yaw rate", [VEHICLE_YAW_RATE_DEG_S], "yaw rate [deg/s]\n(about +z up, + = turning left)"),
        ("speed", [VEHICLE_SPEED_M_S], "speed [m/s]"),
        ("vehicle roll", [VEHICLE_ROLL_DEG], "vehicle roll [deg]\n(+ = right side down)"),
        (HEAD_ROLL_PANEL, heads, "head roll [deg]\n(earth vertical, + = right side down)"),
    ]


def _drawn(signals: pd.DataFrame, cols: list[str]) -> bool:
    return bool(cols) and any(c in signals and np.isfinite(signals[c]).any() for c in cols)


def _panels(
    signals: pd.DataFrame, chosen: Sequence[str] | None, origin: Mapping[str, str]
) -> list[tuple[list[str], str]]:
    """(columns, y label) of the panels with data among ``chosen`` (default: all), the label naming the
    stream a panel comes from when ``origin`` says."""
    return [
        (cols, f"{lab}\nstream {origin[name]}" if name in origin else lab)
        for name, cols, lab in _candidates(signals)
        if _drawn(signals, cols) and (chosen is None or name in chosen)
    ]


def missing_panels(signals: pd.DataFrame) -> list[str]:
    """The panels the figure leaves out because their signal has no valid sample (or no stream gives
    it: no head stream, no speed channel), in page order."""
    return [name for name, cols, _ in _candidates(signals) if not _drawn(signals, cols)]


def missing_reasons(ov: DriveOverview, quantities: set[str] | None) -> dict[str, str]:
    """Why each panel of the figure of ``ov`` is missing (:func:`missing_panels`): the quantity no stream
    gives (``quantities``: what a recording's streams give, ``None`` for a session), else the finding of
    the stage that left it empty."""
    reasons = {}
    for panel in missing_panels(ov.signals):
        need = next((q for q, ps in QUANTITY_PANELS.items() if panel in ps), None)
        absent = panel == HEAD_ROLL_PANEL or (need is not None and need not in (quantities or ()))
        if quantities is not None and absent and panel in _WHY_ABSENT:
            reasons[panel] = _WHY_ABSENT[panel]
            continue
        codes = _PANEL_CODES.get(panel, (Code.FRAMES_FAILED,))
        why = next((f"{f.code}: {f.message}" for f in ov.findings if f.code in codes), None)
        if why is None and panel == "vehicle roll" and absent and quantities is not None:
            why = "no stream gives an orientation, and none could be estimated from acc + gyr"
        if why is None and panel == "speed":  # a session's speed: NaN only when no source gives one
            why = _WHY_ABSENT[panel]
        reasons[panel] = why or "no valid sample on the pipeline's grid (see the findings below)"
    return reasons


def _shade(ax: Axes, runs: Sequence[tuple[int, float, float]], stills: Sequence[tuple[float, float]]) -> None:
    for a, b in stills:
        ax.axvspan(a, b, color=STILL_COLOR, alpha=0.6, lw=0, zorder=0)
    for _, a, b in runs:
        ax.axvspan(a, b, color=RUN_COLOR, alpha=0.35, lw=0, zorder=0)


def plot_recording(
    signals: pd.DataFrame,
    runs: Sequence[tuple[int, float, float]],
    stills: Sequence[tuple[float, float]],
    *,
    title: str,
    footer: str = "",
    panels: Sequence[str] | None = None,
    origin: Mapping[str, str] | None = None,
    reasons: Mapping[str, str] | None = None,
) -> Figure:
    """One A4 page: a panel per signal present (:data:`msdata.schema.OVERVIEW_COLUMNS` and the head
    rolls) over the vehicle timeline, the runs shaded orange and numbered, the still periods grey; the
    caption lists every window (s) so that they can be copied into ``segmentation.windows``.

    ``panels``: the names (:data:`PANELS`) to draw, default all; ``origin``: panel → the stream it
    comes from (written under its label); ``reasons``: panel → why it is missing (in the caption)."""
    drawn = _panels(signals, panels, origin or {})
    fig = figure_page(title, footer)
    missing = [p for p in missing_panels(signals) if panels is None or p in panels]
    why = reasons or {}
    plain = [p for p in missing if p not in why]
    not_drawn = "".join(f" Not drawn: {p} ({why[p]})." for p in missing if p in why)
    not_drawn += f" Not drawn, no valid sample: {', '.join(plain)}." if plain else ""
    if not drawn:
        empty = "Nothing to draw: no signal of this drive has a valid sample on the pipeline's grid."
        caption(fig, 1.2, empty + not_drawn + " `msdata plot` lists the findings that say why.")
        return fig
    return _draw(fig, signals, drawn, runs, stills, missing, not_drawn)


def _draw(
    fig: Figure,
    signals: pd.DataFrame,
    panels: list[tuple[list[str], str]],
    runs: Sequence[tuple[int, float, float]],
    stills: Sequence[tuple[float, float]],
    missing: list[str],
    not_drawn: str,
) -> Figure:
    band = min(2.0 * len(panels), 8.6)
    axes = grid_axes(fig, 1.0, band, len(panels), 1, sharex=True, hspace_in=0.22, left_in=1.2)
    t = signals["t_s"].to_numpy(dtype=float)
    cut = decimate(len(t), 2500)
    roles = _head_roll_roles()
    for (cols, label), (ax,) in zip(panels, axes, strict=True):
        _shade(ax, runs, stills)
        for c in cols:
            role = roles.get(c)
            color = ROLE_COLORS[role] if role else "k"
            ax.plot(t[cut], signals[c].to_numpy(dtype=float)[cut], color=color, lw=0.6)
        ax.set_ylabel(label, fontsize=7)
        ax.grid(alpha=0.3)
        ax.locator_params(axis="y", nbins=4)
        if ax is not axes[-1][0]:
            ax.tick_params(labelbottom=False)
    top = axes[0][0]
    for run, a, b in runs:
        top.text(
            (a + b) / 2, 1.02, f"run {run}", transform=top.get_xaxis_transform(), ha="center", fontsize=7
        )
    axes[-1][0].set_xlabel("time [s] (vehicle timeline)")
    windows = ", ".join(f"run {r}: {a:.2f}-{b:.2f} s" for r, a, b in runs) or "no run detected"
    still = ", ".join(f"{a:.1f}-{b:.1f} s" for a, b in stills) or "none"
    heads = " Head roll: blue = driver, red = passenger." if HEAD_ROLL_PANEL not in missing else ""
    caption(
        fig,
        1.0 + band + 0.2,
        f"Orange: the runs the pipeline cuts ({windows}). Grey: the still periods it uses for the mountings "
        f"and the model's start ({still}).{heads} Signals on the pipeline's grid, after the mountings."
        + not_drawn,
    )
    return fig


def write_recording_figure(
    path: str | Path,
    signals: pd.DataFrame,
    runs: Sequence[tuple[int, float, float]],
    stills: Sequence[tuple[float, float]],
    *,
    title: str,
    panels: Sequence[str] | None = None,
    origin: Mapping[str, str] | None = None,
    reasons: Mapping[str, str] | None = None,
) -> Path:
    """:func:`plot_recording` written atomically to ``path`` (``.pdf``: the reports' fonts and no
    dates; ``.png``: 150 dpi)."""
    import matplotlib.pyplot as plt

    from msdata.fileio import atomic_path
    from msdata.report._pdf import RC, _quiet_font_lookup

    target = Path(path)
    pdf = target.suffix.lower() == ".pdf"
    # a PNG is drawn by Agg with the TrueType fonts matplotlib ships, not the PDF standard fonts
    core = ("pdf.use14corefonts", "font.family", "font.sans-serif", "font.monospace", "font.weight")
    rc: dict[str, Any] = {k: v for k, v in RC.items() if pdf or (k not in core and "weight" not in k)}
    meta = {"CreationDate": None, "ModDate": None, "Creator": "msdata"} if pdf else None
    with _quiet_font_lookup(), plt.rc_context(cast(Any, rc)), atomic_path(target) as tmp:
        fig = plot_recording(
            signals,
            runs,
            stills,
            title=title,
            footer="msdata plot",
            panels=panels,
            origin=origin,
            reasons=reasons,
        )
        fig.savefig(tmp, format="pdf" if pdf else "png", dpi=150, metadata=meta)
        plt.close(fig)
    return target
