"""The group report's first page: what was found, in words, and typeset tables.

A results paragraph in the paper's style (Wada, Fujisawa & Doi 2018, §4.2), generated from the
statistics table: per test which quantity differed between which groups, in which direction, the
median difference with its unit, n, z, the exact p (``p < 0.001`` below the last decimal), the effect
size r; then a table of the tests (headers with units and n) and a table of the group means.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from msdata.report._layout import A4, PAGE_MARGIN_IN
from msdata.report._typeset import (
    ROW_PITCH,
    TABLE_PT,
    Table,
    draw_lines,
    draw_table,
    fitted,
    paragraph_height,
    paragraph_lines,
    table_height,
)
from msdata.schema import (
    CORR_LAT_ACC_HEAD_ROLL,
    MSI_BY_PARAMS,
    MSI_COLUMNS,
    RMS_HEAD_ROLL_DEG,
    RMS_HEAD_ROLL_DEMEANED_DEG,
    RMS_LAT_ACC_M_S2,
    parse_msi_column,
)

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

    from msdata.report._pdf import Outputs

__all__ = ["draw_summary_page", "means_rows", "quantity", "results_paragraph", "sentence", "test_rows"]

ROLE_WORDS = {"driver": "drivers", "passenger": "passengers"}
QUANTITIES: dict[str, tuple[str, str]] = {
    RMS_HEAD_ROLL_DEG: ("RMS head roll (about the declared zero)", "deg"),
    RMS_HEAD_ROLL_DEMEANED_DEG: ("RMS head roll (about the run mean)", "deg"),
    CORR_LAT_ACC_HEAD_ROLL: ("correlation r(a_y, head roll)", ""),
    RMS_LAT_ACC_M_S2: ("RMS lateral acceleration", "m/s²"),
}
"""Metric column → (words, unit) for the text and the tables."""
SHORT: dict[str, str] = {
    RMS_HEAD_ROLL_DEG: "RMS head roll",
    RMS_HEAD_ROLL_DEMEANED_DEG: "RMS head roll (demeaned)",
    CORR_LAT_ACC_HEAD_ROLL: "r(a_y, head roll)",
    RMS_LAT_ACC_M_S2: "RMS a_y",
}
"""Metric column → its short name in the tables' cells and headers."""
MAX_TESTS_SAID = 9
"""More tests than this: the paragraph says the first ones (whole sentences) and points to Table 1."""
ALPHA = 0.05


def quantity(metric: str) -> tuple[str, str]:
    """(words, unit) of a statistics table's ``metric``: ``("predicted MSI (slalom peak, wada2018)",
    "%")`` for ``msi_slalom_peak_pct__wada2018``; a MISC model parameter by its description."""
    if metric in QUANTITIES:
        return QUANTITIES[metric]
    parsed = parse_msi_column(metric)
    if parsed:
        return f"predicted MSI ({parsed[0].replace('_', ' ')}, {parsed[1]})", "%"
    for q, stem in MSI_COLUMNS.items():
        if metric == stem:
            return f"predicted MSI ({q.replace('_', ' ')})", "%"
    from msdata.svc.params import MISCParams, ranges_of

    ranges = ranges_of(MISCParams)
    if metric in ranges:
        unit = ranges[metric][3]
        return f"personal MISC model's {ranges[metric][4]} ({metric})", "" if unit == "1" else unit
    return metric.replace("_", " "), ""


def short_label(metric: str, sep: str = " ") -> str:
    """A table's name of ``metric`` with its unit: ``"RMS head roll (demeaned) [deg]"``, ``"MSI slalom
    peak, wada2018 [%]"``; ``sep="\\n"`` puts what follows the unit on a second line."""
    name, unit = quantity(metric)
    u = f"[{unit or '-'}]"
    parsed = parse_msi_column(metric)
    if metric in SHORT:
        main, paren, rest = SHORT[metric].partition(" (")
        return f"{main} {u}{sep}({rest}" if paren else f"{main} {u}"
    if parsed:
        return f"MSI {parsed[0].replace('_', ' ')} {u}{sep}{parsed[1]}"
    if name.startswith("predicted MSI ("):
        return f"MSI {name.removeprefix('predicted MSI (').rstrip(')')} {u}"
    return f"{metric} {u}"


def _unit(unit: str) -> str:
    return f" {unit}" if unit else ""


def _groups(r: Mapping[Any, Any]) -> tuple[str, str, str]:
    """(x in words, y in words, the comparison's kind: roles, conditions or sets)."""
    x, y = str(r["x_label"]), str(r["y_label"])
    if x in ROLE_WORDS and y in ROLE_WORDS:
        return ROLE_WORDS[x], ROLE_WORDS[y], "roles"
    if " vs " in str(r.get("condition", "")):
        return f"the {x}", f"the {y} condition", "conditions"
    return f"the {x} set", f"the {y} set", "sets"


def _where(r: Mapping[Any, Any], kind: str) -> str:
    cond = str(r.get("condition", ""))
    who = " (drivers)" if str(r.get("family", "")) == MSI_BY_PARAMS else ""
    if kind == "conditions":
        return " (all participant × role pairs)"
    if not cond or cond == "all":
        return who
    return f" in the {cond} condition{who}"


def _finite(r: Mapping[Any, Any], key: str) -> float:
    v = r.get(key)
    try:
        f = float(v)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return float("nan")
    return f


def decisive_p(r: Mapping[Any, Any]) -> tuple[float, str]:
    """The p a sentence judges by: the exact p when the table has one (the paper's n are small), else
    the normal approximation's; with its name."""
    pe = _finite(r, "p_exact")
    if math.isfinite(pe):
        return pe, "Monte Carlo p" if r.get("p_exact_method") == "permutation_mc" else "exact p"
    return _finite(r, "p"), "p"


def _verdict(r: Mapping[Any, Any], alpha: float) -> str:
    """``"was lower for drivers than for passengers"`` or ``"did not differ significantly between
    drivers and passengers"`` (by :func:`decisive_p`)."""
    x, y, kind = _groups(r)
    z = _finite(r, "z")
    p, _ = decisive_p(r)
    if math.isfinite(p) and p < alpha and math.isfinite(z) and z != 0:
        more = "higher" if z > 0 else "lower"
        return f"was {more} for {x} than for {y}" if kind == "roles" else f"was {more} in {x} than in {y}"
    return f"did not differ significantly between {x} and {y}"


def _numbers(r: Mapping[Any, Any]) -> str:
    """``median difference driver - passenger = -1.04; z = -2.20, n = 6, ties = 0, p = 0.028, exact
    p = 0.031, two-tailed; effect size r = 0.898``."""
    from msdata.stats import p_text, paper_r

    _, unit = quantity(str(r["metric"]))
    z, n = _finite(r, "z"), int(r["n"])
    p, p_name = decisive_p(r)
    md = _finite(r, "median_diff")
    tails = "two-tailed" if r.get("alternative", "two-sided") == "two-sided" else "one-tailed"
    test = f"z = {z:.2f}, n = {n}, ties = {int(_finite(r, 'zeros') or 0)}, {p_text(_finite(r, 'p'))}"
    if p_name != "p":
        test += f", {p_text(p, name=p_name)}"
    items = [
        f"median difference {r['x_label']} - {r['y_label']} = {md:#.3g}{_unit(unit)}"
        if math.isfinite(md)
        else "",
        f"{test}, {tails}",
        f"effect size r = {paper_r(z, int(_finite(r, 'n_ranked') or n)):.3f}",
    ]
    return "; ".join(i for i in items if i)


def sentence(rows: Sequence[Mapping[Any, Any]], alpha: float = ALPHA) -> str:
    """The tests of one quantity and family in one sentence, as the paper words them: ``"The
    correlation r(a_y, head roll) was lower for drivers than for passengers in the mild condition
    (median difference driver - passenger = -1.15; z = -2.20, n = 6, ties = 0, p = 0.028, exact p =
    0.031, two-tailed; effect size r = 0.898) and in the hard condition (...)."``"""
    name, _ = quantity(str(rows[0]["metric"]))
    parts, last = [], ""
    for k, r in enumerate(rows):
        verdict = _verdict(r, alpha)
        where = _where(r, _groups(r)[2]).strip()
        clause = f"{where} ({_numbers(r)})".strip()
        if k == 0:
            parts.append(f"The {name} {verdict} {clause}")
        elif verdict == last:
            parts.append(f"and {clause}")
        else:
            parts.append(f"but {verdict} {clause}")
        last = verdict
    text = parts[0] + "".join(f"{',' if p.startswith('but') else ''} {p}" for p in parts[1:])
    return text + "."


def _compared(rows: Sequence[Mapping[Any, Any]]) -> str:
    """``"drivers with passengers, the conditions and the parameter sets"``: what the tests compare."""
    words = {"roles": "drivers with passengers", "conditions": "the conditions", "sets": "the parameter sets"}
    kinds = {_groups(r)[2] for r in rows}
    said = [w for k, w in words.items() if k in kinds]
    return ", ".join(said[:-1]) + (" and " if len(said) > 1 else "") + said[-1]


def results_paragraph(stats: pd.DataFrame, *, alpha: float = ALPHA) -> str:
    """The findings in words: what was tested and how significance is judged, then one sentence per
    quantity and family of the statistics table (its tests in table order; the first
    :data:`MAX_TESTS_SAID` tests)."""
    if not len(stats):
        return "No statistics were computed (too few paired participants; see the findings)."
    rows = stats.to_dict("records")
    groups: dict[tuple[str, str], list[Mapping[Any, Any]]] = {}
    for r in rows:
        groups.setdefault((str(r["family"]), str(r["metric"])), []).append(r)
    intro = (
        "Wilcoxon signed-rank tests (the paper's convention: differences x - y, zero differences "
        "dropped, normal approximation without continuity correction, two-tailed; one value per "
        f"participant × condition × role; effect size r = |z|/sqrt(n)) compared {_compared(rows)}. "
        f"A difference is called significant when the exact p < "
        f"{alpha:g} (uncorrected; Holm's correction in Table 1)."
    )
    said, told = [], 0
    for g in groups.values():
        take = g[: max(MAX_TESTS_SAID - told, 0)]
        if not take:
            break
        said.append(sentence(take, alpha))
        told += len(take)
    if told < len(rows):
        said.append(f"Table 1 and the Wilcoxon section list all {len(rows)} tests.")
    return " ".join([intro, *said])


TEST_HEADER = (
    "quantity [unit]",
    "x - y",
    "condition",
    "n\npairs",
    "median\nx - y",
    "z",
    "p",
    "exact\np",
    "Holm\nexact p",
    "r",
    "RBC",
)


def test_rows(stats: pd.DataFrame) -> list[tuple[str, ...]]:
    """One row per test of the statistics table, the cells of :data:`TEST_HEADER`."""
    from msdata.stats import p_text, paper_r

    def p_cell(v: float) -> str:
        return p_text(v, name="").removeprefix(" = ").strip() if math.isfinite(v) else "-"

    out: list[tuple[str, ...]] = []
    for r in stats.to_dict("records") if len(stats) else []:
        n = int(r["n"])
        md = _finite(r, "median_diff")
        out.append(
            (
                short_label(str(r["metric"])),
                f"{r['x_label']} - {r['y_label']}",
                str(r["condition"]),
                str(n),
                f"{md:#.3g}" if math.isfinite(md) else "-",
                f"{_finite(r, 'z'):.2f}",
                p_cell(_finite(r, "p")),
                p_cell(_finite(r, "p_exact")),
                p_cell(_finite(r, "p_exact_holm")),
                f"{paper_r(_finite(r, 'z'), int(_finite(r, 'n_ranked') or n)):.3f}",
                f"{_finite(r, 'rbc'):.3f}",
            )
        )
    return out


# ---------------------------------------------------------------------- drawing
@dataclass
class Cursor:
    """Where the next element of a page goes: inches from the top of the page."""

    fig: Figure
    y_in: float

    @property
    def width_in(self) -> float:
        return A4[0] - 2 * PAGE_MARGIN_IN

    def text(self, text: str, size: float, *, gap: float = 0.0) -> None:
        """Wrapped text at the left margin (lines at an even pitch), then ``gap`` inches."""
        lines = paragraph_lines(text, size)
        draw_lines(self.fig, self.y_in, lines, size)
        self.y_in += self.height(text, size) + gap

    def height(self, text: str, size: float) -> float:
        return paragraph_height(len(paragraph_lines(text, size)), size)

    def table(self, header: Sequence[str], rows: Sequence[Sequence[str]], size: float = TABLE_PT) -> None:
        """A table (:func:`msdata.report._typeset.draw_table`): the first :data:`TEXT_COLS` columns
        left-aligned, the numbers right-aligned, set smaller when it would be wider than the page."""
        tables, size = fitted(Table(tuple(header), tuple(map(tuple, rows)), TEXT_COLS, TEXT_COLS))
        for t in tables:
            self.y_in = draw_table(self.fig, self.y_in, t, size)

    @staticmethod
    def table_height(rows: int, size: float = TABLE_PT, header_lines: int = 2) -> float:
        return table_height(rows, size, header_lines)


TEXT_COLS = 3
"""The leading columns of a table that hold words (left-aligned); the others hold numbers."""


def means_rows(o: Outputs) -> tuple[list[str], list[tuple[str, ...]]]:
    """The group means per condition × role: the statistics' head roll, the correlation, the RMS
    lateral acceleration (each participant's mean over their runs, then the mean over participants)
    and the statistics' MSI per set (one value per participant: their exposure's, or the mean over
    their runs)."""
    from msdata.report._pdf import conditions_of
    from msdata.schema import msi_column
    from msdata.stats import cell_means

    m, q = o.metrics, o.msi_quantity
    motion = [c for c in (o.head_roll_column, CORR_LAT_ACC_HEAD_ROLL, RMS_LAT_ACC_M_S2) if c in m]
    a = cell_means(m, motion).reset_index()
    mt = o.msi_table()
    msi = [msi_column(q, p) for p in o.params if msi_column(q, p) in mt.columns]
    b = cell_means(mt, msi).reset_index() if msi and len(mt) else None
    header = ["condition", "role", "n\nparticipants"]
    header += [short_label(c, "\n") for c in [*motion, *msi]]
    rows = []
    for cond in conditions_of(m):
        for role in ROLE_WORDS:
            ra = a[(a["condition"] == cond) & (a["role"] == role)]
            if not len(ra):
                continue
            cells = [cond, role, str(int(ra["cells"].iloc[0]))]
            cells += [_num(float(ra[c].iloc[0]), 3) for c in motion]
            rb = b[(b["condition"] == cond) & (b["role"] == role)] if b is not None else None
            cells += [_num(float(rb[c].iloc[0]), -3) if rb is not None and len(rb) else "-" for c in msi]
            rows.append(tuple(cells))
    return header, rows


def _num(v: float, nd: int) -> str:
    if not math.isfinite(v):
        return "-"
    return f"{v:#.{-nd}g}" if nd < 0 else f"{v:.{nd}f}"


def draw_summary_page(fig: Figure, o: Outputs) -> None:
    """The first page of the group report on ``fig`` (a new A4 page with its title): the session in one
    line, the results paragraph, Table 1 (the tests, as many rows as fit; all of them in the Wilcoxon
    section) and Table 2 (the means)."""
    from msdata.report._pdf import conditions_of, durations_text

    m = o.metrics
    sess = o.provenance.get("session", {})
    cur = Cursor(fig, 1.0)
    people = m["participant"].nunique() if len(m) else 0
    cur.text(
        f"Session {sess.get('name')} ({sess.get('date') or 'no date'}): {people} participants, "
        f"conditions {', '.join(conditions_of(m)) or 'none'}; {durations_text(o) or 'no runs'}.",
        8.0,
        gap=0.12,
    )
    cur.text("Results", 10.5, gap=0.02)
    cur.text(results_paragraph(o.stats), 8.5, gap=0.15)
    header, means = means_rows(o) if len(m) else ([], [])
    note1 = (
        "Table 1: Wilcoxon signed-rank tests, one row per test. Unit of analysis: one value per participant "
        "× condition × role (the mean over the participant's runs; the MSI: their exposure's value). "
        "x - y: the difference tested; n pairs: the non-zero differences; median x - y in the quantity's "
        "unit; z signed (> 0: x tends to exceed y); p: normal approximation, exact p: exact permutation "
        "distribution, both two-tailed; Holm within each family of tests; r = |z|/sqrt(n) (z rounded to "
        "2 decimals, as the paper); RBC: rank-biserial correlation (T+ - T-)/(T+ + T-)."
    )
    note2 = (
        "Table 2: means over the participants (n participants) per condition and role; each participant's "
        "value is the mean over their runs (head roll against the earth vertical, RMS about the run mean "
        "unless the run chose otherwise; r > 0: the head rolls centrifugally), the MSI their exposure's "
        "(the statistics' quantity). Cells from drives with a critical finding left out."
    )
    tests = test_rows(o.stats)
    room = A4[1] - 0.7 - cur.y_in - cur.height(note1, 7) - 0.3
    if means:
        room -= 0.3 + Cursor.table_height(len(means)) + cur.height(note2, 7)
    fits = max(int(room / (7.0 * ROW_PITCH / 72.0)) - 2, 1)
    if len(tests) > fits:
        note1 += f" The first {fits - 1} of {len(tests)} tests; all in the Wilcoxon section."
        tests = tests[: fits - 1]
    if tests:
        cur.table(TEST_HEADER, tests)
        cur.text(note1, 7.0, gap=0.25)
    if means:
        cur.table(header, means)
        cur.text(note2, 7.0)
