"""The group report ``reports/group.pdf``.

Pages (all A4 portrait): the findings (:mod:`msdata.report._summary`: a results paragraph generated
from the statistics and typeset tables of the tests and the means), then the details (session, one
mean per quantity over the participants, what the statistics compare, the Wilcoxon tests — per test
the result with the exact and Holm's p, n, the pairs and how they were paired, who was dropped and
why, a flag when n < 5 or the exact and normal p disagree —, the findings per code and provenance)
flowing over as many pages as it needs, then figure pages with two figures each (the paper's
Figs. 10–12 on the statistics' quantities, the drivers' MSI under the parameter sets), each with a
caption saying what bars and points are and how long the runs were.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from msdata.findings import Code
from msdata.report._figures import MAX_LABELLED, plot_param_comparison, plot_role_comparison
from msdata.report._layout import (
    A4,
    CAPTION_CHARS,
    _save,
    caption,
    caption_height,
    figure_page,
    grid_axes,
    template_page,
    wrap,
)
from msdata.report._pdf import (
    CELL_COLUMNS,
    MOTION_COLUMNS,
    SIGNS_LINES,
    Column,
    Outputs,
    choices_line,
    conditions_of,
    durations_text,
    findings_by_code,
    human_data_text,
    load_outputs,
    msi_cols,
    pdf_file,
    provenance_lines,
    sort_conditions,
    table_of,
)
from msdata.report._summary import draw_summary_page, quantity
from msdata.report._typeset import Table, TextFlow
from msdata.schema import (
    CORR_LAT_ACC_HEAD_ROLL,
    EXPOSURE_MSI,
    msi_column,
    parse_msi_column,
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
        return caption_height(len(wrap(self.caption, CAPTION_CHARS)))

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


def _sentence_case(text: str) -> str:
    """``text`` with its first letter upper-case (the rest as it is, unlike ``str.capitalize``)."""
    return text[:1].upper() + text[1:]


def _y_words(column: str) -> str:
    """``"the RMS head roll (about the run mean) [deg]"`` for a caption (:func:`quantity`)."""
    name, unit = quantity(column)
    return f"the {name} [{unit or '-'}]"


def _params_of(column: str) -> str:
    parsed = parse_msi_column(column)
    return parsed[1] if parsed else column


def _role_block(o: Outputs, table: pd.DataFrame, value: str, title: str, what: str, per: str) -> Block:
    conds = conditions_of(table)
    many = table["participant"].nunique() > MAX_LABELLED
    ids = "too many to label them (the pairs are listed with the tests)" if many else "labelled with their id"
    text = (
        f"Bars: mean ± SD over the participants ({_n_text(table, value, conds)}); points: each "
        f"participant's value (the mean over their {per} in that condition and role); a grey line joins a "
        f"participant's two roles, {ids}. Blue: driver; red: passenger. y: {_y_words(value)}, "
        f"{what}. {_sentence_case(durations_text(o))}."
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
    from msdata.svc.params import models_role

    shown = [(p, msi_column(q, p)) for p in o.params if msi_column(q, p) in mt.columns]
    cols = [c for _, c in shown]
    for p, col in shown:
        if not models_role(p, "passenger"):
            continue  # a model of drivers only: no driver-passenger comparison (the sets' block shows it)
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
        conds = conditions_of(mt)
        text = (
            f"Drivers only. Bars: mean ± SD over the drivers; points joined by a line: one driver's "
            f"{q.replace('_', ' ')} MSI (mean over their {per}) under each parameter set "
            f"({', '.join(_params_of(c) for c in cols)}). {_sentence_case(durations_text(o))}."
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


def _test_title(r: Mapping[Any, Any]) -> str:
    """What a test compares, in words: ``"RMS head roll (about the run mean) [deg], mild: driver vs
    passenger (head_roll_by_role, rms_head_roll_demeaned_deg)"``."""
    words, unit = quantity(str(r["metric"]))
    pair = f"{r['x_label']} vs {r['y_label']}"
    where = pair if str(r["condition"]) == pair else f"{r['condition']}: {pair}"
    return f"{_sentence_case(words)}{f' [{unit}]' if unit else ''}, {where} ({r['family']}, {r['metric']})"


def test_entries(o: Outputs) -> list[tuple[str, list[str]]]:
    """(what is compared, the details) per test of the statistics table; last, with an empty title,
    the comparisons not computed."""
    from msdata.stats import p_text

    st = o.stats
    out: list[tuple[str, list[str]]] = []
    for r in st.to_dict("records") if len(st) else []:
        n = int(r["n"])
        text = str(r["text"])
        if "exact p" not in text and "p_exact" in r:  # a table of an older msdata
            text += f"; {p_text(float(r['p_exact']), name='exact p')}"
        pairs = str(r.get("pairs") or "")
        paired = pairs.replace(",", ", ") or "-"
        by = f" by {r['pairing']}" if isinstance(r.get("pairing"), str) and r["pairing"] else ""
        dropped = r.get("dropped") if "dropped" in r else ", ".join(dropped_of(str(r.get("findings") or "")))
        details = [
            text,
            f"n = {n} non-zero pairs ({int(r.get('zeros', 0))} zero); paired{by}: {paired}",
            f"dropped: {dropped if isinstance(dropped, str) and dropped else 'nobody'}",
        ]
        flags = []
        if n < MIN_N:
            flags.append(f"n = {n} < {MIN_N}: too few pairs for a reliable test")
        if bool(r.get("disagree", False)):
            flags.append("the exact p and the normal approximation disagree at alpha: report the exact p")
        if flags:
            details.append("FLAG: " + "; ".join(flags))
        out.append((_test_title(r), details))
    f = o.findings
    skipped = (
        f[f["code"] == Code.COMPARISON_SKIPPED] if len(f) and "code" in f else f.iloc[0:0] if len(f) else f
    )
    if len(skipped):
        out.append(
            ("", ["Comparisons not computed:", *(" ".join(str(msg).split()) for msg in skipped["message"])])
        )
    return out


STATS_INTRO = (
    "One value per participant × condition × role (an exposure): the exposure or slalom MSI of the "
    "exposures table, or the mean over the cell's runs. z is signed: z > 0 when the first-named group "
    "tends to exceed the second (d = x - y), the direction also in words; normal approximation without "
    "continuity correction, tie-corrected variance; the exact p beside it (a flag when they disagree "
    "at alpha = 0.05); Holm's p within each family of tests; r = |z|/sqrt(n); RBC = (T+ - T-)/(T+ + T-); "
    "the share of pairs with x > y (a zero difference counts half). Cells from a drive with a critical "
    "finding are left out, named under each test."
)


def _text(o: Outputs, flow: TextFlow) -> None:
    """The text of the report: the session, then (with runs) one mean per quantity per condition × role,
    over the participants (the statistics' unit: each participant's mean over their runs, or their
    exposure's value)."""
    m = o.metrics
    flow.add("", *_intro(o))
    if not len(m):
        return
    motion = list(MOTION_COLUMNS)
    means = _cell_means(m, [c for c, _, _ in motion])
    flow.add(
        "Means over participants (each participant's mean over their runs)",
        "n: the participants averaged. Head roll against the earth vertical, RMS about the declared zero "
        "and about the run's mean; r and lag: vehicle a_y against head roll (lag > 0: the head after the "
        "vehicle); f_lat: the dominant frequency of a_y; T: the mean run.",
        table_of(means, [*KEYS, *motion], keys=2)[0],
        *_left_out(means),
    )
    _exposure_msi_text(o, flow)
    run_cols = msi_cols(o.params, ("run_end", "run_peak"))
    runs = _cell_means(m, [c for c, _, _ in run_cols])
    flow.add(
        "Predicted MSI per run [%], means over participants (each participant's mean over their runs)",
        "The model over a run's window only (end of the run, and peak when the run is followed by rest). "
        "n: the participants averaged.",
        table_of(runs, [*KEYS, *run_cols], keys=2)[0],
    )


KEYS: tuple[Column, ...] = (*CELL_COLUMNS, ("cells", "n", 0))
"""The identity columns of a means table: condition, role and how many participants were averaged."""


def _cell_means(table: pd.DataFrame, cols: Sequence[str]) -> pd.DataFrame:
    """:func:`msdata.stats.cell_means` as a flat table (sound cells, as the statistics)."""
    from msdata.stats import cell_means

    return sort_conditions(cell_means(table, cols).reset_index(), ["condition"], conditions_of(table))


def _left_out(means: pd.DataFrame) -> list[str]:
    n = int(means["unsound"].sum()) if "unsound" in means else 0
    if not n:
        return []
    return [f"({n} participant × condition × role cells from drives with a critical finding left out.)"]


def _intro(o: Outputs) -> tuple[str, str]:
    """The session, the participants and rows, the conditions, the run durations, the choices; the signs."""
    m = o.metrics
    sess = o.provenance.get("session", {})
    return (
        f"Session {sess.get('name')} ({sess.get('date') or 'date not given'}): "
        f"{m['participant'].nunique() if len(m) else 0} participants, {len(m)} run × role rows; conditions "
        f"{', '.join(conditions_of(m)) or 'none'}. {_sentence_case(durations_text(o) or 'no runs')}. "
        f"{choices_line(o)}",
        " ".join(SIGNS_LINES),
    )


def _exposure_msi_text(o: Outputs, flow: TextFlow) -> None:
    """The exposure and slalom MSI means per condition × role over the participants, one exposure each
    (nothing without an exposures table). The drive MSI of a single recording is not averaged here: a
    participant's exposure chains all their recordings of a condition and role."""
    from msdata.schema import EXPOSURE_MSI

    e = getattr(o, "exposures", None)
    if e is None or not len(e):
        return
    cols = [c for c in msi_cols(o.params, EXPOSURE_MSI) if c[0] in e.columns]
    if not cols:
        return
    means = _cell_means(e, [c for c, _, _ in cols])
    flow.add(
        "Predicted MSI per exposure [%], means over participants (one exposure each)",
        "The 6-DOF SVC model over a participant's exposure (all their recordings of a condition and "
        "role, chained in time), then the rest (exposure end / peak); slalom: the model fed the slalom "
        "runs only. n: the participants averaged; - : no value (a set for drivers has none for passengers).",
        table_of(means, [*KEYS, *cols], keys=2)[0],
        *_left_out(means),
        human_data_text(o.params),
    )


def _tests_text(o: Outputs, flow: TextFlow) -> None:
    """Every test in one table (as Table 1 on the first page), then each test in words with its pairs
    and who was dropped."""
    from msdata.report._summary import TEST_HEADER, test_rows

    entries = [f"{title}: {'; '.join(d)}." if title else " ".join(d) for title, d in test_entries(o)]
    rows = test_rows(o.stats) if len(o.stats) else []
    table = [Table(tuple(TEST_HEADER), tuple(rows), text_cols=3, keys=3)] if rows else []
    flow.add(
        "Wilcoxon signed-rank tests (paper convention)",
        STATS_INTRO,
        *table,
        *(entries or ["no statistics (see the findings)"]),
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
        first = figure_page("Group report: head tilt of drivers and passengers", footer)
        draw_summary_page(first, o)
        _save(pdf, first)
        flow = TextFlow("Group report: the details", footer)
        _text(o, flow)
        _tests_text(o, flow)
        flow.add(
            "Data-quality findings, per code (all of them: findings.csv)",
            *findings_by_code(o.findings, examples=2),
        )
        flow.add("Provenance", provenance_lines(o))
        flow.render(pdf)
        if len(o.metrics):
            _figure_pages(pdf, _blocks(o), "Group report: drivers vs passengers", footer)
    plt.close("all")
    return path
