"""The group report ``reports/group.pdf``.

Pages (all A4 portrait): the text (session, means, what the statistics compare, the Wilcoxon tests —
per test n, the pairs, who was dropped and why, a flag when n < 5 —, the findings per code and
provenance) flowing over as many pages as it needs, then figure pages with two figures each (the
paper's Figs. 10–12 on the statistics' quantities, the drivers' MSI under the parameter sets), each with
a caption saying what bars and points are and how long the runs were.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from msdata.report._figures import MAX_LABELLED, plot_param_comparison, plot_role_comparison
from msdata.report._layout import A4, TextFlow, _save, caption, grid_axes, template_page, wrap
from msdata.report._pdf import (
    SIGNS_LINES,
    Column,
    Outputs,
    choices_line,
    durations_text,
    findings_by_code,
    fmt,
    load_outputs,
    msi_cols,
    pdf_file,
    provenance_lines,
    table_lines,
)
from msdata.schema import (
    CORR_LAT_ACC_HEAD_ROLL,
    EXPOSURE_MSI,
    LAT_FREQ_HZ,
    RMS_HEAD_ROLL_DEG,
    RMS_HEAD_ROLL_DEMEANED_DEG,
    RMS_LAT_ACC_M_S2,
    XCORR_LAG_S,
    msi_column,
)

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.axes import Axes
    from matplotlib.backends.backend_pdf import PdfPages

__all__ = ["dropped_of", "write_group_report"]

MIN_N = 5
"""Below this many non-zero pairs a test is flagged (the normal approximation is coarse; read p_exact)."""
PANELS_PER_ROW = 3
ROW_IN = 2.9
CAPTION_CHARS = 125

MOTION_COLUMNS: tuple[Column, ...] = (
    ("condition", "cond", 0),
    ("role", "role", 0),
    ("duration_s", "T[s]", 1),
    (RMS_HEAD_ROLL_DEG, "RMS roll[deg]", 2),
    (RMS_HEAD_ROLL_DEMEANED_DEG, "RMS-mean[deg]", 2),
    (CORR_LAT_ACC_HEAD_ROLL, "r(ay,roll)", 3),
    (XCORR_LAG_S, "lag[s]", 2),
    (RMS_LAT_ACC_M_S2, "RMS ay[m/s2]", 2),
    (LAT_FREQ_HZ, "f_lat[Hz]", 3),
)
"""The head-motion table of the group means (one row per condition × role)."""

MSI_MEANING = {
    "slalom_peak": "the model over the participant's slalom runs of the condition and role only (rest "
    "outside the runs, each run Hann-weighted), then the rest; its maximum",
    "slalom_end": "the model over the slalom runs only; at the exposure's last sample",
    "exposure_peak": "the model over all the recordings of the condition and role chained in time, then "
    "the rest; its maximum",
    "exposure_end": "the model over all the recordings chained in time; at the last recorded sample",
    "run_peak": "the model over the run's window, then the rest; its maximum",
    "run_end": "the model over the run's window; at its last sample",
}


@dataclass
class Block:
    """One figure of a figure page: a title, a row (or rows) of panels, a caption."""

    title: str
    panels: int
    draw: Callable[[list[Axes]], Any]
    caption: str

    @property
    def rows(self) -> int:
        return -(-max(self.panels, 1) // PANELS_PER_ROW)

    @property
    def ncols(self) -> int:
        return max(min(self.panels, PANELS_PER_ROW), 2)  # one condition: a half-width panel, not stretched

    def caption_in(self) -> float:
        return len(wrap(self.caption, CAPTION_CHARS)) * 7 * 1.3 / 72

    def height(self) -> float:
        return 0.4 + self.rows * ROW_IN + 0.05 + self.caption_in() + 0.3

    def layout(self) -> tuple[int, int, int, float]:
        """What the page's axes depend on (the template key)."""
        return self.rows, self.ncols, self.panels, round(self.caption_in(), 3)


def _block_axes(fig: Any, top: float, b: Block) -> list[Axes]:
    axes = grid_axes(
        fig, top + 0.4, b.rows * ROW_IN, b.rows, b.ncols, sharey=True, left_in=1.15, wspace_in=0.15
    )
    return [ax for row in axes for ax in row]


def _draw_block(fig: Any, top: float, b: Block, axes: list[Axes]) -> None:
    w, h = A4
    fig.text(0.6 / w, 1 - top / h, b.title, fontsize=10, va="top")
    for ax in axes[b.panels :]:
        ax.set_axis_off()
    b.draw(axes[: b.panels])
    caption(fig, top + 0.4 + b.rows * ROW_IN + 0.05, b.caption, width=CAPTION_CHARS)


def _figure_pages(pdf: PdfPages, blocks: Sequence[Block], title: str, footer: str) -> None:
    page: list[Block] = []
    room = A4[1] - 1.0 - 0.5
    for b in blocks:
        if page and sum(x.height() for x in page) + b.height() > room:
            _render_page(pdf, page, title, footer)
            page = []
        page.append(b)
    if page:
        _render_page(pdf, page, title, footer)


def _render_page(pdf: PdfPages, blocks: Sequence[Block], title: str, footer: str) -> None:
    tops = [1.0 + sum(x.height() for x in blocks[:k]) for k in range(len(blocks))]

    def make(fig: Any) -> list[list[Axes]]:
        return [_block_axes(fig, t, b) for t, b in zip(tops, blocks, strict=True)]

    fig, axes = template_page(("blocks", *(b.layout() for b in blocks)), title, footer, make)
    for t, b, ax in zip(tops, blocks, axes, strict=True):
        _draw_block(fig, t, b, ax)
    _save(pdf, fig)


def _n_text(table: pd.DataFrame, value: str, conds: Sequence[str]) -> str:
    from msdata.report._figures import ROLES

    parts = []
    for c in conds:
        sub = table[(table["condition"] == c) & table[value].notna()]
        parts.append(
            f"{c}: " + ", ".join(f"{sub.loc[sub.role == r, 'participant'].nunique()} {r}s" for r in ROLES)
        )
    return "; ".join(parts)


def _role_block(o: Outputs, table: pd.DataFrame, value: str, title: str, what: str, per: str) -> Block:
    conds = sorted(table["condition"].unique())
    many = table["participant"].nunique() > MAX_LABELLED
    ids = "too many to label them (the pairs are listed with the tests)" if many else "labelled with their id"
    text = (
        f"Bars: mean ± SD over the participants ({_n_text(table, value, conds)}); points: each "
        f"participant's value (the mean over their {per} in that condition and role); a grey line joins a "
        f"participant's two roles, {ids}. Blue: driver; red: passenger. y: {value}, "
        f"{what}. {durations_text(o)}."
    )
    return Block(
        title, len(conds), lambda axes: plot_role_comparison(table, value, conditions=conds, axes=axes), text
    )


def _blocks(o: Outputs) -> list[Block]:
    m = o.metrics
    blocks = [
        _role_block(
            o,
            m,
            o.head_roll_column,
            "Fig. 10: RMS head roll angle during the runs",
            "the RMS head roll of a run (against the earth vertical)",
            "runs",
        ),
        _role_block(
            o,
            m,
            CORR_LAT_ACC_HEAD_ROLL,
            "Fig. 11: correlation of vehicle lateral acceleration and head roll",
            "Pearson r(a_y, head roll) over a run; > 0 the head rolls centrifugally (passively)",
            "runs",
        ),
    ]
    mt, q = o.msi_table(), o.msi_quantity
    per = "exposures" if q in EXPOSURE_MSI else "runs"
    cols = [msi_column(q, p) for p in o.params if msi_column(q, p) in mt.columns]
    for col, p in zip(cols, o.params, strict=False):
        blocks.append(
            _role_block(
                o,
                mt,
                col,
                f"Fig. 12: predicted MSI, {q.replace('_', ' ')} ({p})",
                f"{MSI_MEANING[q]}, %",
                per,
            )
        )
    if len(cols) > 1:
        conds = sorted(mt["condition"].unique())
        text = (
            f"Drivers only. Bars: mean ± SD over the drivers; points joined by a line: one driver's "
            f"{q.replace('_', ' ')} MSI (mean over their {per}) under each parameter set "
            f"({', '.join(cols)}). {durations_text(o)}."
        )
        blocks.append(
            Block(
                "Drivers' predicted MSI under the parameter sets (paper §4.2.3)",
                len(conds),
                lambda axes: plot_param_comparison(mt, cols, role="driver", conditions=conds, axes=axes),
                text,
            )
        )
    return blocks


def dropped_of(findings_text: str) -> list[str]:
    """Who a comparison dropped and why, from its ``findings`` text (``unpaired_dropped`` and
    ``no_valid_runs`` of :mod:`msdata.stats`): ``["P07 (no passenger)", "P03 (no valid run)"]``."""
    out: list[str] = []
    for m in re.finditer(r"unpaired [^:]*: (.*?)(?:;|$)", findings_text):
        found = [x.strip() for x in re.findall(r"[^,]+?\([^)]*\)", m.group(1))]
        out += [x for x in found if not x.startswith("(count")]
    for m in re.finditer(r"no valid run \(all NaN\) for (.*?); pair", findings_text):
        out += [f"{x.strip()} (no valid run)" for x in m.group(1).split(",")]
    return out


def stats_lines(o: Outputs) -> list[str]:
    """Per test: the paper-style result, exact p, n and the pairs, who was dropped and why, and a flag
    when n < 5; then the comparisons that could not be computed."""
    st = o.stats
    lines: list[str] = []
    for r in st.to_dict("records") if len(st) else []:
        n = int(r["n"])
        holm = f", p_holm = {r['p_holm']:.3f}" if "p_holm" in r else ""
        lines.append(f"{r['family']} / {r['metric']} / {r['condition']}: {r['x_label']} vs {r['y_label']}")
        lines.append(f"    {r['text']}; exact p = {fmt(r['p_exact'])}{holm}")
        pairs = str(r.get("pairs") or "")
        paired = pairs.replace(",", ", ") or "-"
        lines.append(f"    n = {n} non-zero pairs ({int(r.get('zeros', 0))} zero); paired: {paired}")
        dropped = dropped_of(str(r.get("findings") or ""))
        lines.append(f"    dropped: {', '.join(dropped) if dropped else 'nobody'}")
        flags = []
        if n < MIN_N:
            flags.append(f"n = {n} < {MIN_N}: too few pairs for a reliable test")
        if bool(r.get("disagree", False)):
            flags.append("the exact p and the normal approximation disagree at alpha")
        if flags:
            lines.append("    FLAG: " + "; ".join(flags))
    f = o.findings
    skipped = (
        f[(f["code"] == "comparison_skipped")] if len(f) and "code" in f else f.iloc[0:0] if len(f) else f
    )
    if len(skipped):
        lines += ["", "Comparisons not computed:"]
        lines += [f"    {' '.join(str(msg).split())}" for msg in skipped["message"]]
    return lines or ["no statistics (see the findings)"]


def _text(o: Outputs, flow: TextFlow) -> None:
    """The text of the report: the session, then (with runs) the means of the head motion and the MSI."""
    m = o.metrics
    flow.add("", _intro_lines(o))
    if not len(m):
        return
    means = m.groupby(["condition", "role"]).mean(numeric_only=True).reset_index()
    flow.add("Means over participants and runs", table_lines(means, MOTION_COLUMNS, keys=2))
    _drive_msi_text(o, flow)
    flow.add(
        "Predicted MSI per run [%], mean over runs",
        [
            "The model over a run's window only (end of the run, and peak when the run is followed by rest).",
            *table_lines(
                means,
                [("condition", "cond", 0), ("role", "role", 0), *msi_cols(o.params, ("run_end", "run_peak"))],
                keys=2,
            ),
        ],
    )


def _intro_lines(o: Outputs) -> list[str]:
    """The session, the participants and rows, the conditions, the run durations, the choices, the signs."""
    m = o.metrics
    sess = o.provenance.get("session", {})
    return [
        f"Session: {sess.get('name')}   date: {sess.get('date') or 'not given'}",
        f"Participants: {m['participant'].nunique() if len(m) else 0}   run × role rows: {len(m)}",
        "Conditions: " + (", ".join(sorted(m["condition"].unique())) if len(m) else "none"),
        (durations_text(o) or "no runs").capitalize() + ".",
        choices_line(o),
        *SIGNS_LINES,
    ]


def _drive_msi_text(o: Outputs, flow: TextFlow) -> None:
    """The exposure MSI means per condition × role, over the exposures (the statistics' unit: one per
    participant × condition × role; nothing without an exposures table)."""
    e = o.exposures
    if e is None or not len(e):
        return
    dm = e.groupby(["condition", "role"]).mean(numeric_only=True).reset_index()
    n = e.groupby(["condition", "role"]).size().to_numpy()
    flow.add(
        "Predicted MSI per exposure [%], mean over the exposures (participant × condition × role)",
        [
            f"n = {int(n.min())}–{int(n.max())} exposures per cell. Exposure MSI: the 6-DOF SVC model over "
            "all the recordings of a participant in a condition and role, chained in time, then the rest; "
            "slalom MSI: the same with the runs only (rest outside them). Peak = the maximum, with the rest.",
            *table_lines(
                dm,
                [
                    ("condition", "cond", 0),
                    ("role", "role", 0),
                    ("duration_s", "T[s]", 0),
                    *msi_cols(o.params, ("exposure_peak", "slalom_peak")),
                ],
                keys=2,
            ),
        ],
    )


def write_group_report(out_dir: str | Path, *, outputs: Outputs | None = None) -> Path:
    """Write ``reports/group.pdf``: the paper's Figs. 10–12 on the statistics' quantities (mean ± SD
    bars, individual points), the drivers under the parameter sets, the Wilcoxon tests with n, the pairs
    and who was dropped, the findings per code and provenance. Every page is A4 portrait."""
    import matplotlib.pyplot as plt

    o = outputs if outputs is not None else load_outputs(out_dir)
    version = str(o.provenance.get("msdata_version", ""))
    sess = o.provenance.get("session", {})
    path = o.out_dir / "reports" / "group.pdf"
    footer = f"msdata {version} · session {sess.get('name')} · group report"
    with pdf_file(
        path,
        f"msdata group report: session {sess.get('name')}",
        f"session {sess.get('name')}: drivers vs passengers",
        version,
    ) as pdf:
        flow = TextFlow("Group report: head tilt of drivers and passengers", footer)
        _text(o, flow)
        flow.add(
            "Wilcoxon signed-rank tests (paper convention)",
            [
                "z > 0 when the first-named group tends to exceed the second; normal approximation "
                "without continuity correction, tie-corrected variance; r = |z|/sqrt(n); each "
                "participant's mean over runs (or drives).",
                "",
                *stats_lines(o),
            ],
        )
        flow.add(
            "Data-quality findings, per code (all of them: findings.csv)",
            findings_by_code(o.findings, examples=2),
        )
        flow.add("Provenance", provenance_lines(o))
        flow.render(pdf)
        if len(o.metrics):
            _figure_pages(pdf, _blocks(o), "Group report: drivers vs passengers", footer)
    plt.close("all")
    return path
