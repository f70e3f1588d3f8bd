"""Figures and files of the model-against-human-data comparison (:mod:`msdata.svc.validation`).

One figure per dataset: predicted against observed incidence with the identity line and the ±6 points
band of the data's own uncertainty; then, for the 2-h tables, incidence against frequency per
acceleration level (observed points, the model's lines) for each parameter set, and for the time courses
the observed points with the model's curves. matplotlib is imported lazily with the Agg backend.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from msdata.fileio import atomic_path, atomic_write_text
from msdata.svc.figure_parts import STYLES, new_figure, prediction_scatter
from msdata.svc.figures_user import condition_slug, plot_km_condition, plot_user_dataset
from msdata.svc.human_data import DATASETS
from msdata.svc.validation import ValidationResult, dataset_title, frequency_curves, time_course_curves

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from msdata.svc.fit import FitResult

__all__ = ["km_table", "model_curves", "plot_dataset", "write_validation"]

CURVE_FREQ_HZ = np.geomspace(0.06, 0.8, 29)
"""Frequencies of the model's lines in the incidence-against-frequency panels, Hz."""


def model_curves(result: ValidationResult, *, n_jobs: int = -1) -> dict[str, pd.DataFrame]:
    """The model's lines for :func:`plot_dataset`: ``"frequency"`` (every set on
    :data:`CURVE_FREQ_HZ` at every acceleration level of the 2-h tables) and ``"time_course"`` (every
    set, every minute, for the time-course conditions). Same method and step as ``result``."""
    cond = result.conditions[result.conditions["dataset"].isin(list(DATASETS))]
    kw: dict[str, Any] = {"method": result.method, "dt_s": result.dt_s, "n_jobs": n_jobs}
    out: dict[str, pd.DataFrame] = {}
    ends = cond[cond["dataset"] != "mccauley1976_time_course"]
    if len(ends):
        levels = np.unique(ends["a_rms_g"].to_numpy())
        out["frequency"] = frequency_curves(list(result.params), levels, CURVE_FREQ_HZ, **kw)
    tc = cond[cond["dataset"] == "mccauley1976_time_course"].drop_duplicates(["freq_hz", "a_rms_g"])
    if len(tc):
        out["time_course"] = time_course_curves(
            list(result.params), tc["freq_hz"].to_numpy(), tc["a_rms_g"].to_numpy(), **kw
        )
    return out


def _frequency_panel(ax: Axes, cond: pd.DataFrame, curves: pd.DataFrame | None, name: str) -> None:
    import matplotlib as mpl

    levels = np.unique(cond["a_rms_g"].to_numpy())
    cmap = mpl.colormaps["viridis"]
    for i, a in enumerate(levels):
        colour = cmap(i / max(1, levels.size - 1))
        obs = cond[cond["a_rms_g"] == a]
        ax.plot(obs["freq_hz"], obs["observed_pct"], "o", color=colour, ms=4, label=f"{a:.3g} g")
        if curves is not None:
            line = curves[(curves["params"] == name) & np.isclose(curves["a_rms_g"], a)]
            ax.plot(line["freq_hz"], line["predicted_pct"], "-", color=colour, lw=1)
    from matplotlib.ticker import FixedLocator, NullFormatter, ScalarFormatter

    ax.set_xscale("log")
    ax.xaxis.set_major_locator(FixedLocator([0.07, 0.1, 0.2, 0.3, 0.5, 0.7]))
    ax.xaxis.set_major_formatter(ScalarFormatter())
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("incidence after 2 h [%]")
    ax.set_ylim(-2, 100)
    ax.set_title(f"{name}: points observed, lines model", fontsize=8)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=6, title="RMS accel.", title_fontsize=6, ncol=2)


def _time_panel(ax: Axes, cond: pd.DataFrame, curves: pd.DataFrame | None) -> None:
    keys = list(dict.fromkeys(zip(cond["freq_hz"], cond["a_rms_g"], strict=True)))
    for i, (f, a) in enumerate(keys):
        colour = f"C{i}"
        obs = cond[(cond["freq_hz"] == f) & (cond["a_rms_g"] == a)].drop_duplicates("t_min")
        ax.plot(obs["t_min"], obs["observed_pct"], "o", color=colour, label=f"observed {f:g} Hz {a:g} g")
        if curves is None:
            continue
        sel = curves[np.isclose(curves["freq_hz"], f) & np.isclose(curves["a_rms_g"], a)]
        for j, (_, grp) in enumerate(sel.groupby("params", sort=False)):
            ax.plot(grp["t_min"], grp["predicted_pct"], STYLES[j % len(STYLES)], color=colour, lw=1)
    if curves is not None:
        for j, name in enumerate(dict.fromkeys(curves["params"])):
            ax.plot([], [], STYLES[j % len(STYLES)], color="0.2", lw=1, label=f"model {name}")
    ax.set_xlabel("time from the start [min]")
    ax.set_ylabel("incidence [%]")
    ax.set_ylim(-2, 100)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=6)


def plot_dataset(
    result: ValidationResult, dataset: str, curves: dict[str, pd.DataFrame] | None = None
) -> Figure:
    """The figure of one dataset (see the module docstring).

    Parameters
    ----------
    result
        Output of :func:`~msdata.svc.validation.validate`.
    dataset
        A dataset of ``result``.
    curves
        :func:`model_curves` (without it the model's lines are left out).

    Returns
    -------
    matplotlib.figure.Figure
    """
    if result.user_data(dataset) is not None:
        return plot_user_dataset(result, dataset)
    cond = result.conditions[result.conditions["dataset"] == dataset]
    summary = result.summary[result.summary["dataset"] == dataset]
    curves = curves or {}
    names = list(dict.fromkeys(cond["params"]))
    if dataset == "mccauley1976_time_course":
        fig = new_figure(10.0, 4.6)
        axes = fig.subplots(1, 2)
        prediction_scatter(axes[0], cond, summary)
        _time_panel(axes[1], cond, curves.get("time_course"))
    else:
        ncol = min(3, 1 + len(names))
        nrow = int(np.ceil((1 + len(names)) / ncol))
        fig = new_figure(4.2 * ncol, 3.9 * nrow)
        axes = np.atleast_1d(fig.subplots(nrow, ncol)).reshape(-1)
        prediction_scatter(axes[0], cond, summary)
        for ax, name in zip(axes[1:], names, strict=False):
            _frequency_panel(ax, cond[cond["params"] == name], curves.get("frequency"), name)
        for ax in axes[1 + len(names) :]:
            ax.set_visible(False)
    fig.suptitle(
        f"{dataset_title(dataset)}: SVC model ({result.method}, dt {result.dt_s:g} s) vs observed\n"
        "incidence = vomiting, vertical-motion simulator (not a car); data uncertainty ±6 points",
        fontsize=8,
    )
    return fig


def _save(fig: Figure, path: Path) -> Path:
    meta = {"Creator": "msdata", "CreationDate": None} if path.suffix == ".pdf" else {"Software": "msdata"}
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=130, metadata=meta, format=path.suffix.lstrip("."))
    return path


def _write_user(result: ValidationResult, out: Path, formats: Sequence[str]) -> dict[str, Path]:
    """The user datasets' tables and per-condition Kaplan–Meier figures."""
    paths: dict[str, Path] = {}
    if result.user_curves is not None:
        text = result.user_curves.to_csv(index=False, float_format="%.6g")
        paths["curves_csv"] = atomic_write_text(out / "validation_curves.csv", text)
    if result.survival is not None:
        text = result.survival.to_csv(index=False, float_format="%.6g")
        paths["survival_csv"] = atomic_write_text(out / "validation_survival.csv", text)
        paths["km_csv"] = atomic_write_text(
            out / "validation_km.csv", km_table(result).to_csv(index=False, float_format="%.6g")
        )
    for data in result.user:
        if data.kind != "time_to_event":
            continue
        for k, c in enumerate(data.conditions):
            fig = plot_km_condition(result, data.name, k)
            for fmt in formats:
                name = f"validation_{data.name}_km_{condition_slug(k, c.label)}.{fmt}"
                paths[f"{data.name}_km_{k + 1}_{fmt}"] = _save(fig, out / name)
    return paths


def km_table(result: ValidationResult) -> pd.DataFrame:
    """The Kaplan–Meier estimates of every time-to-event condition of ``result``: ``dataset``,
    ``condition``, ``t_min`` (distinct event times), ``n_at_risk``, ``n_events``, ``survival``,
    ``incidence_pct`` = 100·(1 − Ŝ), ``incidence_low_pct`` / ``incidence_high_pct`` (95 % log–log band),
    ``greenwood`` (Σ d/(n(n − d)); Var Ŝ = Ŝ²·greenwood)."""
    import pandas as pd

    frames = []
    for data in result.user:
        if data.kind != "time_to_event":
            continue
        for c in data.conditions:
            km = c.kaplan_meier()
            lo, hi = km.incidence_band_pct()
            frames.append(
                pd.DataFrame(
                    {"dataset": data.name, "condition": c.label, "t_min": km.times / 60.0,
                     "n_at_risk": km.n_at_risk.astype(int), "n_events": km.n_events.astype(int),
                     "survival": km.survival, "incidence_pct": km.incidence_pct(),
                     "incidence_low_pct": lo, "incidence_high_pct": hi, "greenwood": km.greenwood}
                )
            )  # fmt: skip
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def write_validation(
    result: ValidationResult,
    out_dir: str | os.PathLike[str],
    *,
    fit: FitResult | None = None,
    formats: Sequence[str] = ("png",),
    n_jobs: int = -1,
) -> dict[str, Path]:
    """Write the tables and one figure per dataset (atomic writes).

    Files: ``validation_conditions.csv``, ``validation_summary.csv``, ``validation_<dataset>.<fmt>``
    per dataset and format (``"png"`` and/or ``"pdf"``), and with ``fit`` ``validation_fit.csv`` (one
    row per free parameter) and ``validation_fit.json`` (the whole fit summary). With user data also
    ``validation_curves.csv`` (the model's MSI(t) per user condition and set) and, for time-to-event
    files, ``validation_survival.csv`` (the Kaplan–Meier comparison per condition and set),
    ``validation_km.csv`` (the Kaplan–Meier estimates) and one figure per condition,
    ``validation_<dataset>_km_<k>_<label>.<fmt>``
    (:func:`~msdata.svc.figures_user.plot_km_condition`).

    Returns
    -------
    dict
        Paths by kind (``conditions_csv``, ``summary_csv``, ``<dataset>_<fmt>``, ``fit_csv``,
        ``fit_json``, ``curves_csv``, ``survival_csv``, ``km_csv``, ``<dataset>_km_<k>_<fmt>``).
    """
    bad = [f for f in formats if f not in ("png", "pdf")]
    if bad:
        from msdata.errors import ParameterError, describe

        raise ParameterError(
            describe("unknown figure format", field="formats", expected="png or pdf", found=repr(bad))
        )
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {
        "conditions_csv": atomic_write_text(
            out / "validation_conditions.csv", result.conditions.to_csv(index=False, float_format="%.6g")
        ),
        "summary_csv": atomic_write_text(
            out / "validation_summary.csv", result.summary.to_csv(index=False, float_format="%.6g")
        ),
    }
    curves = model_curves(result, n_jobs=n_jobs)
    for ds in dict.fromkeys(result.conditions["dataset"]):
        fig = plot_dataset(result, str(ds), curves)
        for fmt in formats:
            paths[f"{ds}_{fmt}"] = _save(fig, out / f"validation_{ds}.{fmt}")
    if result.user:
        paths |= _write_user(result, out, formats)
    if fit is not None:
        paths["fit_csv"] = atomic_write_text(
            out / "validation_fit.csv", fit.to_frame().to_csv(index=False, float_format="%.6g")
        )
        paths["fit_json"] = atomic_write_text(
            out / "validation_fit.json", json.dumps(fit.to_dict(), indent=2) + "\n"
        )
    return paths
