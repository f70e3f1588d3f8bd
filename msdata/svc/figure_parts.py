"""What the validation figures of the published datasets (:mod:`msdata.svc.figures`) and of a user's
own data (:mod:`msdata.svc.figures_user`) share: a new figure (matplotlib imported lazily, Agg
backend), the predicted-against-observed incidence panel, and the line styles of the parameter sets."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from msdata.svc.human_data import UNCERTAINTY_PCT

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["MARKERS", "STYLES", "new_figure", "prediction_scatter"]

MARKERS = ("o", "s", "^", "D", "v", "P", "X")
"""Markers of the parameter sets, in order."""
STYLES = ("-", "--", "-.", ":")
"""Line styles of the parameter sets' model curves, in order."""


def new_figure(width: float, height: float) -> Figure:
    """A figure of ``width`` × ``height`` inches, constrained layout, without pyplot."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), layout="constrained")


def prediction_scatter(ax: Axes, cond: pd.DataFrame, summary: pd.DataFrame) -> None:
    """Predicted against observed incidence per parameter set (identity line, ± the data uncertainty)."""
    lim = (-3.0, 103.0)
    x = np.array(lim)
    ax.fill_between(x, x - UNCERTAINTY_PCT, x + UNCERTAINTY_PCT, color="0.85", label="±6 points")
    ax.plot(x, x, color="0.3", lw=1, label="identity")
    for i, (name, grp) in enumerate(cond.groupby("params", sort=False)):
        row = summary[summary["params"] == name].iloc[0]
        ax.scatter(
            grp["observed_pct"],
            grp["predicted_pct"],
            marker=MARKERS[i % len(MARKERS)],
            s=22,
            label=f"{name}: RMSE {row['rmse_pct']:.1f}, r {row['pearson_r']:.2f} ({row['role']})",
        )
    ax.set_xlim(*lim)
    ax.set_ylim(*lim)
    ax.set_aspect("equal")
    ax.set_xlabel("observed incidence [%]")
    ax.set_ylabel("predicted incidence [%]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=6, loc="upper left")
