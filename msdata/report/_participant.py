"""The per-participant report ``reports/<participant>.pdf``.

Pages (all A4 portrait): the text (who, drives, metrics per run, drive and run MSI, means, the
participant's own findings per code, provenance) flowing over as many pages as it needs, then one page
of time series per condition (a row per run, up to four runs a page) and one page per two conditions
with head roll vs a_y and the MSI time courses of the exposures (the statistics' quantity); when the
participant rated MISC, one page with
the ratings against the predicted MISC (the published set, and the personal model after a fit).
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from msdata.errors import ParameterError, describe
from msdata.report._figures import (
    ITEM_STYLES,
    PARAM_COLOR_NAMES,
    ROLES,
    plot_condition_timeseries,
    plot_misc_ratings,
    plot_msi_courses,
    plot_roll_scatter,
)
from msdata.report._layout import _save, caption, caption_height, grid_axes, template_page
from msdata.report._pdf import (
    CELL_COLUMNS,
    DURATION_COLUMN,
    MOTION_COLUMNS,
    SIGNS_LINES,
    Column,
    Outputs,
    conditions_of,
    driver_sets_text,
    findings_by_code,
    human_data_text,
    load_outputs,
    modelled_roles_only,
    msi_cols,
    own_findings,
    pdf_file,
    provenance_lines,
    sort_conditions,
    table_of,
)
from msdata.report._typeset import Table, TextFlow
from msdata.schema import (
    LOO_RMSE_MISC,
    RMSE_MISC,
    SOUND,
    T_EXPOSURE_S,
    UNSOUND_REASON,
    misc_params,
    msi_column,
)

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.backends.backend_pdf import PdfPages

__all__ = ["write_participant_report"]

RUNS_PER_PAGE = 4
CONDITIONS_PER_PAGE = 2
SCATTER_CAPTION_IN = caption_height(2)


def _motion_cols() -> list[Column]:
    return [
        ("condition", "condition", 0),
        ("role", "role", 0),
        ("run", "run", 0),
        ("drive", "drive", 0),
        *MOTION_COLUMNS,
    ]


def _mine(o: Outputs, participant: str) -> pd.DataFrame:
    m = o.metrics
    mine = m[m["participant"] == participant] if len(m) else m
    if not len(mine):
        known = sorted(m["participant"].unique()) if len(m) else []
        raise ParameterError(
            describe(
                "no such participant in the metrics",
                file=o.out_dir / "metrics.parquet",
                field="participant",
                expected=", ".join(known) or "a participant of the run",
                found=repr(participant),
            )
        )
    return mine


def _text(o: Outputs, participant: str, mine: pd.DataFrame, flow: TextFlow) -> None:
    """The text of the report: who, head motion per run, drive and run MSI, means over runs."""
    flow.add("", *_intro(o, participant, mine))
    ordered = sort_conditions(mine, ["condition", "role", "run", "drive"])
    table, legend = table_of(ordered, _motion_cols(), keys=4)
    flow.add(
        "Head motion per run",
        "Head roll against the earth vertical, RMS about the declared zero and about the run's mean; r and "
        "lag: the vehicle's lateral acceleration a_y against head roll (lag > 0: the head after the "
        "vehicle); f_lat: the dominant frequency of a_y; MSDV_y: the motion sickness dose value of a_y "
        "(ISO 2631-1 W_f weighting, applied laterally: not standard ISO usage). T: the run's duration.",
        table,
        *legend,
    )
    _drive_msi_text(o, participant, flow)
    _run_msi_text(o, ordered, flow)
    means, left_out = _run_means(ordered)
    cols = [*CELL_COLUMNS, IN_STATISTICS, *MOTION_COLUMNS]
    flow.add(
        "Means over runs",
        "Each quantity's mean over the participant's runs in the condition and role (T: the mean run): "
        "the participant's value in the group statistics and the group means, unless the cell is left "
        'out of them for a critical finding in one of its drives ("in the statistics": no).',
        table_of(means, cols, keys=3)[0],
        *left_out,
    )


IN_STATISTICS: Column = ("in_statistics", "in the\nstatistics", 0)


def _run_means(runs: pd.DataFrame) -> tuple[pd.DataFrame, list[str]]:
    """Per condition × role (in ``runs``' order): the mean of every numeric column over the runs, and
    whether the statistics use the cell (:func:`msdata.stats.cell_values`' ``sound``: no run from a drive
    with a critical finding); the sentences naming the cells left out and why."""
    from msdata.stats import cell_values

    keys = ["condition", "role"]
    means = runs.groupby(keys, sort=False).mean(numeric_only=True).reset_index()
    cells = cell_values(runs).set_index(keys)
    sound = [bool(cells.loc[(c, r), SOUND]) for c, r in zip(means["condition"], means["role"], strict=True)]
    means[IN_STATISTICS[0]] = ["yes" if ok else "no" for ok in sound]
    left_out = [
        f"Left out of the statistics: {c} as {r} ({cells.loc[(c, r), UNSOUND_REASON]})."
        for c, r, ok in zip(means["condition"], means["role"], sound, strict=True)
        if not ok
    ]
    return means, left_out


def _intro(o: Outputs, participant: str, mine: pd.DataFrame) -> tuple[str, str]:
    """Who (with the manifest's metadata), the session, the conditions, the drives per role; the signs."""
    sess = o.provenance.get("session", {})
    meta = o.provenance.get("resolved_manifest", {}).get("participants", {}).get(participant, {})
    extra = ", ".join(f"{k} {v}" for k, v in sorted((meta.get("metadata") or {}).items()))
    as_role = {r: sorted(mine.loc[mine["role"] == r, "drive"].unique()) for r in ROLES}
    who = (
        f"Participant {participant}{f' ({extra})' if extra else ''}; session {sess.get('name')}, "
        f"{sess.get('date') or 'date not given'}; conditions {', '.join(conditions_of(mine))}. "
        + " ".join(f"Drives as {r}: {', '.join(as_role[r]) or 'none'}." for r in ROLES)
    )
    return who, " ".join(SIGNS_LINES)


def _msi_table(
    df: pd.DataFrame, ident: Column, params: Sequence[str], quantities: Sequence[str]
) -> tuple[Table, list[str]]:
    """A table of MSI ``quantities`` per set: condition, role, ``ident`` (the recording or run), T."""
    cols = [*CELL_COLUMNS, ident, DURATION_COLUMN, *msi_cols(params, quantities)]
    table, legend = table_of(modelled_roles_only(df), cols, keys=3)
    drivers_only = driver_sets_text(params)
    return table, [*legend, drivers_only] if drivers_only else legend


def _drive_msi_text(o: Outputs, participant: str, flow: TextFlow) -> None:
    """The exposure MSI table of the participant (one row per condition × role: all their recordings of
    it chained in time), then the drive MSI of each recording."""
    e = o.exposures
    if e is not None and len(e):
        em = sort_conditions(e[e["participant"] == participant], ["condition", "role"])
        table, legend = _msi_table(
            em, ("drives", "recordings", 0), o.params, ("exposure_peak", "slalom_peak")
        )
        flow.add(
            "Predicted MSI per exposure (this participant in a condition and role) [%]",
            "Exposure MSI: the 6-DOF SVC model over all the recordings of the condition and role, chained "
            "in time (rest between them), then the rest; slalom MSI: the same with the slalom runs only "
            "(rest outside the runs; what the statistics compare by default). Peak = the maximum with "
            "the rest. T = first sample to last, s.",
            table,
            *legend,
            human_data_text(o.params),
        )
    d = o.drives
    if d is None or not len(d):
        return
    dm = sort_conditions(d[d["participant"] == participant], ["condition", "role", "drive"])
    rest = f"{float(dm['rest_s'].iloc[0]):g} s" if len(dm) else "the"
    table, legend = _msi_table(dm, ("drive", "drive", 0), o.params, ("drive_end", "drive_peak"))
    flow.add(
        "Predicted MSI per drive (one recording; 6-DOF SVC model) [%]",
        f"The model over the whole recording from its first sample with head data, then {rest} of rest: "
        "end = at the last sample, peak = the maximum over the drive and the rest. T = the model span, s.",
        table,
        *legend,
    )


def _run_msi_text(o: Outputs, ordered: pd.DataFrame, flow: TextFlow) -> None:
    """The run MSI table of the participant's runs (``ordered``: their metrics rows in table order)."""
    table, legend = _msi_table(ordered, ("run", "run", 0), o.params, ("run_end", "run_peak"))
    flow.add(
        "Predicted MSI per run [%]",
        "The model over the run's window only (end = at the run's end, peak = maximum when the run is "
        "followed by rest); it depends on the window's edges. T = the run's duration, s.",
        table,
        *legend,
    )


def _timeseries_pages(pdf: PdfPages, o: Outputs, participant: str, mine: pd.DataFrame, footer: str) -> None:
    for cond in conditions_of(mine):
        cgrp = mine[mine["condition"] == cond]
        runs: list[tuple[int, Any, Any]] = []
        notes: list[str] = []
        for run_key, grp in cgrp.groupby("run", sort=True):
            run = int(cast(int, run_key))
            sig: dict[str, Any] = {}
            for role in ROLES:
                rows = grp[grp["role"] == role]
                sig[role] = o.signals(str(rows["drive"].iloc[0]), run, role) if len(rows) else None
                if len(rows):
                    notes.append(
                        f"run {run} as {role}: {rows['drive'].iloc[0]}, {rows['duration_s'].iloc[0]:.1f} s"
                    )
            runs.append((run, sig["driver"], sig["passenger"]))
        missing = [r for r in ROLES if not (cgrp["role"] == r).any()]
        for k in range(0, len(runs), RUNS_PER_PAGE):
            chunk = runs[k : k + RUNS_PER_PAGE]
            more = (
                f" ({k // RUNS_PER_PAGE + 1}/{-(-len(runs) // RUNS_PER_PAGE)})"
                if len(runs) > RUNS_PER_PAGE
                else ""
            )
            band = min(2.9, 9.0 / len(chunk)) * len(chunk)
            fig, axes = template_page(
                ("timeseries", len(chunk)),
                f"Participant {participant}, {cond}: vehicle and head per run{more}",
                footer,
                partial(
                    grid_axes,
                    top_in=1.25,
                    height_in=band,
                    nrows=len(chunk),
                    ncols=3,
                    left_in=1.2,
                    wspace_in=0.75,
                    sharey="col",
                ),
            )
            plot_condition_timeseries(chunk, axes)
            text = (
                "Blue: the participant's drive as driver; red: their drive as passenger (two drives, so the "
                "vehicle lines differ too). Time since each run's start; "
                + "; ".join(notes)
                + "."
                + (f" No {' or '.join(missing)} drive in this condition." if missing else "")
            )
            caption(fig, 1.25 + band + 0.15, text)
            _save(pdf, fig)


def _courses(
    o: Outputs, participant: str
) -> dict[tuple[str, str], list[tuple[str, Any, dict[str, tuple[float, float]]]]]:
    """(condition, role) → [(exposure, exposure signals, {set: (peak %, peak time s)})] from the exposures
    table: the course of the statistics' MSI (the slalom MSI by default, else the exposure MSI)."""
    e = o.exposures
    out: dict[tuple[str, str], list[tuple[str, Any, dict[str, tuple[float, float]]]]] = {}
    if e is None or not len(e):
        return out
    kind = "slalom" if o.msi_quantity.startswith("slalom") else "exposure"
    for r in sort_conditions(e[e["participant"] == participant], ["condition", "role"]).to_dict("records"):
        sig = o.exposure_signals(str(r["exposure"]))
        if sig is None or not len(sig):
            continue
        peak, when = msi_column(f"{kind}_peak", "{}"), msi_column(f"{kind}_peak_time", "{}")
        peaks = {
            p: (float(r[peak.format(p)]), float(r[when.format(p)])) for p in o.params if peak.format(p) in r
        }
        course = _course(sig, o.params, "slalom_signal" if kind == "slalom" else "signal")
        out.setdefault((str(r["condition"]), str(r["role"])), []).append((str(r["exposure"]), course, peaks))
    return out


def _course(sig: pd.DataFrame, params: Sequence[str], quantity: str) -> pd.DataFrame:
    """An exposure's MSI course in the layout the course figure reads: ``t_s`` = the time since the
    exposure's first sample, ``phase`` motion (recordings and gaps) / rest, ``msi_pct__<set>`` = the
    course of ``quantity`` (the slalom or the exposure MSI)."""
    import pandas as pd

    cols = {
        msi_column("signal", p): sig[msi_column(quantity, p)]
        for p in params
        if msi_column(quantity, p) in sig
    }
    phase = np.where(sig["phase"] == "rest", "rest", "motion")
    return pd.DataFrame({"t_s": sig[T_EXPOSURE_S], "phase": phase, **cols})


def _scatter_msi_axes(fig: Any, *, n: int, band: float, top: float) -> tuple[Any, Any]:
    """The axes of a head-roll-vs-a_y and MSI page: ``n`` conditions × 2 roles, twice."""
    scatter = grid_axes(fig, 1.0, band, n, 2, sharex=True, sharey=True, hspace_in=0.7)
    courses = grid_axes(
        fig, top + SCATTER_CAPTION_IN + 0.35, band, n, 2, sharex=True, sharey=True, hspace_in=0.7
    )
    return scatter, courses


def _scatter_msi_pages(pdf: PdfPages, o: Outputs, participant: str, mine: pd.DataFrame, footer: str) -> None:
    scatter: dict[tuple[str, str], list[Any]] = {}
    for r in mine.drop_duplicates(["drive", "run", "role"]).to_dict("records"):
        sg = o.signals(str(r["drive"]), int(r["run"]), str(r["role"]))
        if sg is not None:
            scatter.setdefault((str(r["condition"]), str(r["role"])), []).append(sg)
    courses = _courses(o, participant)
    conds = conditions_of(mine)
    peaks = [
        pk for items in courses.values() for _, _, ps in items for pk, _ in ps.values() if np.isfinite(pk)
    ]
    ymax = 1.15 * max(peaks) if peaks else 1.0
    colours = ", ".join(
        f"{PARAM_COLOR_NAMES[k % len(PARAM_COLOR_NAMES)]} {p}" for k, p in enumerate(o.params)
    )
    for k in range(0, len(conds), CONDITIONS_PER_PAGE):
        chunk = conds[k : k + CONDITIONS_PER_PAGE]
        band = 2.05 * len(chunk)
        top = 1.0 + band + 0.1
        fig, (sc, ms) = template_page(
            ("scatter_msi", len(chunk)),
            f"Participant {participant}: head roll vs a_y, and the predicted MSI",
            footer,
            partial(_scatter_msi_axes, n=len(chunk), band=band, top=top),
        )
        plot_roll_scatter(scatter, sc, chunk)
        caption(
            fig,
            top,
            "Every run's samples joined in time order (at most 1500 drawn a panel); "
            "r = Pearson r over all samples. Blue: as driver; red: as passenger.",
        )
        top += SCATTER_CAPTION_IN
        plot_msi_courses(courses, o.params, ms, chunk)
        ms[0][0].set_ylim(0.0, ymax)
        caption(
            fig,
            top + 0.35 + band + 0.1,
            f"{_course_meaning(o)}; dotted vertical line: the end of the last recording; triangle: the "
            f"{_peak_words(o)} (of the exposures table, what the statistics compare), which comes minutes "
            "after the motion. "
            f"Exposures: {_drive_names(courses, chunk)}. "
            f"One colour per parameter set ({colours}); "
            f"{_style_text(courses, chunk)}. All MSI panels share the y scale. {driver_sets_text(o.params)}",
        )
        _save(pdf, fig)


def _peak_words(o: Outputs) -> str:
    kind = "slalom" if o.msi_quantity.startswith("slalom") else "exposure"
    return f"{kind} MSI peak"


def _course_meaning(o: Outputs) -> str:
    if o.msi_quantity.startswith("slalom"):
        return (
            "Slalom MSI: the 6-DOF SVC model over the participant's slalom runs of the condition and role "
            "only (each run Hann-weighted, rest between the runs and recordings), then the rest"
        )
    return (
        "Exposure MSI: the 6-DOF SVC model over all the participant's recordings of the condition and "
        "role, chained in time (rest between recordings), then the rest (car stopped, head still)"
    )


def _style_text(courses: dict[tuple[str, str], list[Any]], conds: list[str]) -> str:
    """What the line styles of the MSI panels mean: one per exposure of a panel."""
    most = max((len(courses.get((c, r), [])) for c in conds for r in ROLES), default=0)
    if most <= 1:
        return "one exposure a panel, solid"
    names = ("solid", "dashed", "dotted", "dash-dotted")
    return "line style per exposure of a panel, in the order listed: " + ", ".join(
        names[k % len(ITEM_STYLES)] for k in range(most)
    )


def _drive_names(courses: dict[tuple[str, str], list[Any]], conds: list[str]) -> str:
    parts = []
    for c in conds:
        for r in ROLES:
            names = [d for d, _, _ in courses.get((c, r), [])]
            if names:
                parts.append(f"{c} as {r}: {', '.join(names)}")
    return "; ".join(parts) or "none"


def write_participant_report(
    out_dir: str | Path, participant: str, *, outputs: Outputs | None = None
) -> Path:
    """Write ``reports/<participant>.pdf``: who, when, conditions and the metrics of both roles, the
    time series of every run, head roll vs a_y, the drive MSI time courses with their peaks, the
    participant's own findings (per code) and provenance. Every page is A4 portrait."""
    import matplotlib.pyplot as plt

    o = outputs if outputs is not None else load_outputs(out_dir)
    mine = _mine(o, participant)
    version = str(o.provenance.get("msdata_version", ""))
    sess = o.provenance.get("session", {})
    path = o.out_dir / "reports" / f"{participant}.pdf"
    footer = f"msdata {version} · session {sess.get('name')} · participant {participant}"
    drives = sorted(mine["drive"].unique())
    title = f"Participant {participant}: head motion and predicted motion sickness"
    with pdf_file(
        path,
        f"msdata report: participant {participant}",
        f"session {sess.get('name')}, participant {participant}",
        version,
    ) as pdf:
        flow = TextFlow(title, footer)
        _text(o, participant, mine, flow)
        flow.add(
            "Data-quality findings (this participant's streams and their drives' vehicle)",
            *findings_by_code(own_findings(o.findings, o.metrics, participant)),
        )
        flow.add("Provenance", provenance_lines(o, drives))
        flow.render(pdf)
        _timeseries_pages(pdf, o, participant, mine, footer)
        _scatter_msi_pages(pdf, o, participant, mine, footer)
        _misc_page(pdf, o, participant, footer)
    plt.close("all")
    return path


MISC_PANELS_PER_PAGE = 8


def _role_words(role: str) -> str:
    return "driver and passenger" if role == "all" else role


def _fit_words(fit: Any) -> str:
    """The personal model's parameters in words with units (``b = 0.415 m/s² (Hill function
    half-saturation conflict, fitted)``): the published set's description of each field, and whether
    the fit was free to change it (the ``free`` column, comma-separated field names)."""
    from msdata.svc.params import MISCParams, ranges_of

    ranges = ranges_of(MISCParams)
    free = {f.strip() for f in str(fit.get("free", "")).split(",")}
    parts = []
    for name in ("b_m_s2", "K", "beta1_s", "beta2_s"):
        if name not in fit:
            continue
        unit, words = ranges[name][3], ranges[name][4]
        symbol = name.removesuffix("_m_s2").removesuffix("_s")
        how = "fitted" if name in free or "all" in free else "fixed"
        parts.append(f"{symbol} = {float(fit[name]):.3g}{'' if unit == '1' else ' ' + unit} ({words}, {how})")
    return ", ".join(parts)


def _misc_panels(o: Outputs, participant: str) -> list[tuple[str, str, Any, Any, Any]]:
    """(drive, role, drive signals, ratings, personal course) per drive × role the participant rated."""
    r = o.ratings
    if r is None or not len(r):
        return []
    mine = r[(r["participant"] == participant) & r["phase"].isin(["motion", "rest"])]
    c = o.misc_courses
    panels = []
    for (drive, role), rated in mine.groupby(["drive", "role"], sort=True):
        course = None
        if c is not None and len(c):
            course = c[(c["drive"] == drive) & (c["role"] == role) & (c["participant"] == participant)]
        panels.append((str(drive), str(role), o.drive_signals(str(drive), str(role)), rated, course))
    return panels


def _misc_axes(fig: Any, *, nrows: int, band: float) -> Any:
    """The axes of a rated-vs-predicted MISC page: ``nrows`` × 2 panels sharing the MISC scale."""
    return grid_axes(fig, 1.0, band, nrows, 2, sharey=True, hspace_in=0.85)


def _misc_page(pdf: PdfPages, o: Outputs, participant: str, footer: str) -> None:
    """The rated-vs-predicted MISC page(s): a panel per drive × role (two columns)."""
    panels = _misc_panels(o, participant)
    if not panels:
        return
    sets = misc_params(o.ratings.columns, "misc_at_rating") if o.ratings is not None else []
    fits = o.misc_fits
    row = fits[fits["participant"] == participant] if fits is not None and len(fits) else None
    model = ""
    if row is not None and len(row):
        x = row.iloc[0]
        model = (
            f" Personal model (fitted to the ratings as {_role_words(str(x['role']))}): {_fit_words(x)}; "
            f"RMSE {x[RMSE_MISC]:.2f}, leave-one-drive-out RMSE {x[LOO_RMSE_MISC]:.2f} (MISC points)."
        )
    for k in range(0, len(panels), MISC_PANELS_PER_PAGE):
        chunk = panels[k : k + MISC_PANELS_PER_PAGE]
        nrows = (len(chunk) + 1) // 2
        band = 2.25 * nrows
        fig, axes = template_page(
            ("misc", nrows),
            f"Participant {participant}: rated vs predicted MISC",
            footer,
            partial(_misc_axes, nrows=nrows, band=band),
        )
        flat = [ax for axrow in axes for ax in axrow]
        for ax in flat:
            ax.set_axis_on()
        plot_misc_ratings(chunk, sets[0] if sets else None, flat)
        caption(
            fig,
            1.0 + band + 0.1,
            "Dots: the participant's MISC ratings (0-10); dashed: the MISC the published set "
            f"{sets[0] if sets else ''} predicts (the drive model from the drive's first still sample, then "
            "the rest); solid: the personal model fitted to this participant's ratings; dotted vertical "
            "line: the end of the drive. Titles: RMSE against the ratings, MISC points." + model,
        )
        _save(pdf, fig)
