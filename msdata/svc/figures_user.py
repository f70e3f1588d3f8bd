"""Figures of a user's own data (``msdata validate --data``), beside :mod:`msdata.svc.figures`.

Per dataset: predicted against observed incidence (identity line, ±6 points band) and

- incidence at the end: observed incidence per condition with its 95 % Wilson interval from the
  condition's n, and each set's prediction;
- incidence over time: the observed points with the model's MSI(t) per set;
- times to an event: every condition's Kaplan–Meier cumulative incidence with the model's MSI(t);

and for times to an event one figure per condition: the Kaplan–Meier cumulative incidence 100·(1 − Ŝ(t))
as a step curve, its pointwise 95 % band (Greenwood variance, log–log transform), a tick at each censoring
time, and the model's MSI(t) per set with its distances and censored log-likelihood in the legend.
"""

from __future__ import annotations

import re
from typing import TYPE_CHECKING

import numpy as np

from msdata.svc.figure_parts import STYLES, new_figure, prediction_scatter
from msdata.svc.survival import wilson_interval
from msdata.svc.user_data import UserCondition, UserData
from msdata.svc.validation import ValidationResult

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["condition_slug", "plot_km_condition", "plot_user_dataset"]

KM_CAPTION = "Kaplan–Meier cumulative incidence, 95 % pointwise band (Greenwood, log–log)"


def condition_slug(index: int, label: str) -> str:
    """File-name part of a condition: ``"1_heave-0.2-Hz"`` (its position from 1 and its label)."""
    return f"{index + 1}_" + (re.sub(r"[^A-Za-z0-9.]+", "-", label).strip("-") or "condition")


def _end_panel(ax: Axes, cond: pd.DataFrame) -> None:
    names = list(dict.fromkeys(cond["params"]))
    first = cond[cond["params"] == names[0]]
    x = np.arange(len(first))
    lo, hi = wilson_interval(first["observed_pct"].to_numpy() / 100.0, first["n"].to_numpy(dtype=float))
    obs = first["observed_pct"].to_numpy()
    ax.errorbar(x, obs, yerr=[obs - 100 * lo, 100 * hi - obs], fmt="ko", ms=4, capsize=3,
                label="observed, 95 % Wilson interval (n)")  # fmt: skip
    for j, name in enumerate(names):
        pred = cond[cond["params"] == name]["predicted_pct"].to_numpy()
        ax.plot(x + 0.12 * (j + 1), pred, "s", ms=4, color=f"C{j}", label=f"model {name}")
    ax.set_xticks(x, [f"{c}\n{t:g} min" for c, t in zip(first["condition"], first["t_min"], strict=True)],
                  fontsize=6)  # fmt: skip
    ax.set_ylabel("incidence at the end of the exposure [%]")
    ax.set_ylim(-2, 102)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=6)


def _time_panel(ax: Axes, cond: pd.DataFrame, curves: pd.DataFrame, data: UserData) -> None:
    for i, c in enumerate(data.conditions):
        colour = f"C{i}"
        sel = curves[curves["condition"] == c.label]
        for j, (name, grp) in enumerate(sel.groupby("params", sort=False)):
            ax.plot(grp["t_min"], grp["predicted_pct"], STYLES[j % len(STYLES)], color=colour, lw=1,
                    label=f"model {name}" if i == 0 else None)  # fmt: skip
        obs = cond[cond["condition"] == c.label].drop_duplicates("t_min")
        if data.kind == "time_to_event":
            t, y = _km_xy(c)
            ax.step(t, y, where="post", color=colour, lw=1.5, label=f"Kaplan–Meier {c.label}")
        else:
            ax.plot(obs["t_min"], obs["observed_pct"], "o", color=colour, label=f"observed {c.label}")
    ax.set_xlabel("time from the start of the exposure [min]")
    ax.set_ylabel("cumulative incidence [%]" if data.kind == "time_to_event" else "incidence [%]")
    ax.set_ylim(-2, 102)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=6)


def plot_user_dataset(result: ValidationResult, dataset: str) -> Figure:
    """The figure of one user dataset (module docstring)."""
    data = result.user_data(dataset)
    if data is None:
        raise KeyError(dataset)
    cond = result.conditions[result.conditions["dataset"] == dataset]
    summary = result.summary[result.summary["dataset"] == dataset]
    fig = new_figure(10.0, 4.6)
    axes = fig.subplots(1, 2)
    prediction_scatter(axes[0], cond, summary)
    if data.kind == "time_to_event":
        axes[0].set_xlabel("Kaplan–Meier cumulative incidence at the event times [%]")
        axes[0].set_ylabel("model MSI at the event times [%]")
    if data.kind == "end":
        _end_panel(axes[1], cond)
    else:
        curves = _frame(result.user_curves)
        _time_panel(axes[1], cond, curves[curves["dataset"] == dataset], data)
    fig.suptitle(
        f"{data.title}: SVC model ({result.method}, dt {result.dt_s:g} s) vs observed"
        + (f"\n{KM_CAPTION}" if data.kind == "time_to_event" else ""),
        fontsize=8,
    )
    return fig


def plot_km_condition(result: ValidationResult, dataset: str, index: int) -> Figure:
    """One condition of a time-to-event dataset: KM step curve, 95 % band, censoring ticks, MSI(t)."""
    data = result.user_data(dataset)
    if data is None or data.kind != "time_to_event":
        raise KeyError(dataset)
    c = data.conditions[index]
    km = c.kaplan_meier()
    fig = new_figure(6.4, 4.4)
    ax = fig.subplots()
    _km_steps(ax, c)
    curves, surv = _frame(result.user_curves), _frame(result.survival)
    sel = curves[(curves["dataset"] == dataset) & (curves["condition"] == c.label)]
    for j, (name, grp) in enumerate(sel.groupby("params", sort=False)):
        row = surv[(surv["dataset"] == dataset) & (surv["params"] == name) & (surv["condition"] == c.label)]
        r = row.iloc[0]
        ax.plot(grp["t_min"], grp["predicted_pct"], STYLES[j % len(STYLES)], color=f"C{j + 1}", lw=1.2,
                label=f"model MSI(t) {name}: RMSE {r['rmse_km_pct']:.1f}, max {r['max_abs_km_pct']:.1f} "
                f"points, in band {r['n_in_band']}/{r['n_event_times']}, ℓ {r['loglik']:.1f}")  # fmt: skip
    ax.set_xlim(0, c.duration_s / 60.0)
    ax.set_ylim(-2, 102)
    ax.set_xlabel("time from the start of the exposure [min]")
    ax.set_ylabel("cumulative incidence of the event [%]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=6, loc="upper left")
    ax.set_title(
        f"{c.label}: n = {c.n}, {int(c.event.sum())} events, {km.censor_times.size} censored "
        f"({data.path.name})\n{KM_CAPTION}\nℓ: censored log-likelihood, events known to "
        f"{surv['resolution_min'].iloc[0]:g} min (ℓ of the KM itself {_km_ll(surv, dataset, c):.1f})",
        fontsize=7,
    )
    return fig


def _km_ll(surv: pd.DataFrame, dataset: str, c: UserCondition) -> float:
    row = surv[(surv["dataset"] == dataset) & (surv["condition"] == c.label)]
    return float(row["loglik_km"].iloc[0])


def _frame(frame: pd.DataFrame | None) -> pd.DataFrame:
    if frame is None:
        raise KeyError("the result holds no user data")
    return frame


def _km_xy(c: UserCondition) -> tuple[np.ndarray, np.ndarray]:
    """The KM cumulative incidence as post-steps from 0 to the end of follow-up (min, %)."""
    km = c.kaplan_meier()
    y = np.concatenate([[0.0], km.incidence_pct()])
    return np.concatenate([[0.0], km.times / 60.0, [km.follow_up / 60.0]]), np.concatenate([y, y[-1:]])


def _km_steps(ax: Axes, c: UserCondition) -> None:
    km = c.kaplan_meier()
    t, y = _km_xy(c)
    lo, hi = km.incidence_band_pct()
    f = km.incidence_pct()  # where the band is undefined (S = 0) it is drawn as the estimate
    band_lo = np.concatenate([[0.0], np.where(np.isnan(lo), f, lo)])
    band_hi = np.concatenate([[0.0], np.where(np.isnan(hi), f, hi)])
    ax.fill_between(t, np.concatenate([band_lo, band_lo[-1:]]), np.concatenate([band_hi, band_hi[-1:]]),
                    step="post", color="0.8", label="95 % band (log–log)")  # fmt: skip
    ax.step(t, y, where="post", color="k", lw=1.5, label="Kaplan–Meier 100·(1 − S(t))")
    if km.censor_times.size:
        yc = 100.0 * (1.0 - km.survival_at(km.censor_times))
        ax.plot(km.censor_times / 60.0, yc, "|", color="k", ms=9, mew=1.2, label="censored")
