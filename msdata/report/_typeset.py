"""Typeset text pages of the reports: headings, paragraphs in Helvetica, tables with rules and measured
columns (words left-aligned, numbers right-aligned, units with superscripts written ``m/s^{1.5}``), and
monospace lines only where fixed width is the content (file hashes, package versions), flowing over as
many A4 pages as they need.

Presentation only: the cells arrive as text, formatted by the report that owns their numbers.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from msdata.report._layout import (
    A4,
    CHARS_PER_LINE,
    HEADING_PT,
    LINE_IN,
    MAX_TIGHTER,
    PAGE_MARGIN_IN,
    TEXT_PT,
    _save,
    latin,
    template_page,
    wrap,
    wrap_lines,
)

if TYPE_CHECKING:
    from matplotlib.backends.backend_pdf import PdfPages
    from matplotlib.figure import Figure

__all__ = ["Mono", "Para", "Table", "TextFlow", "draw_table", "table_height", "text_width"]

TABLE_PT = 7.0
MIN_TABLE_PT = 6.0
"""A table wider than the page is set smaller down to this size, then split into column groups."""
PARA_PT = 8.0
PARA_SPACING = 1.35
ROW_PITCH = 1.7
"""A table row's height in font sizes (rows closer than this touch: the texts' boxes with descenders)."""
HEADER_PITCH = 1.45
"""The lines of a table's header cell, in font sizes."""
COL_GAP_IN = 0.1
PART_GAP_IN = 0.1
TOP_IN = 1.0
"""Where the text starts below the top of a page (under the title)."""
USABLE_IN = A4[1] - TOP_IN - 0.75
"""The height a text page holds, inches (above the footer)."""
WIDTH_IN = A4[0] - 2 * PAGE_MARGIN_IN
NEAR_EMPTY_IN = 16 * LINE_IN
"""A last text page holding less than this is avoided (the text set tighter, at most ``MAX_TIGHTER``)."""
SUP_SCALE = 0.7
SUP_RISE = 0.38
"""A superscript: 70 % of the size, raised by 38 % of the size."""
SUP_GAP_IN = 0.015
"""Between a superscript and the text beside it (their boxes must not touch)."""
_SUP = re.compile(r"\^\{([^}]*)\}")


@dataclass(frozen=True)
class Para:
    """A paragraph of proportional text."""

    text: str


@dataclass(frozen=True)
class Mono:
    """Lines of fixed-width text (hashes, versions, file lists: where the columns are the content)."""

    lines: tuple[str, ...]


@dataclass(frozen=True)
class Table:
    """A typeset table: ``header`` cells (may hold ``\\n`` and ``^{…}``), ``rows`` of text cells, the
    first ``text_cols`` columns left-aligned (words), the rest right-aligned (numbers); ``keys`` leading
    columns are repeated when the table is split into column groups to fit the page's width."""

    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    text_cols: int = 2
    keys: int = 2
    size: float = TABLE_PT

    def __post_init__(self) -> None:
        bad = [r for r in self.rows if len(r) != len(self.header)]
        if bad:
            raise ValueError(f"a table row has {len(bad[0])} cells, the header {len(self.header)}")


Part = Para | Mono | Table


# ---------------------------------------------------------------------- measuring
_PROBE: list[Any] = []


def _probe() -> tuple[Any, Any]:
    """A figure with a canvas to measure text on (made once) and its renderer."""
    if not _PROBE:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        fig = Figure(figsize=A4)
        FigureCanvasAgg(fig)
        _PROBE.append(fig)
    fig = _PROBE[0]
    return fig, fig.canvas.get_renderer()


def _segments(line: str) -> list[tuple[str, bool]]:
    """``line`` as (text, superscript?) pieces."""
    out: list[tuple[str, bool]] = []
    pos = 0
    for m in _SUP.finditer(line):
        if m.start() > pos:
            out.append((line[pos : m.start()], False))
        out.append((m.group(1), True))
        pos = m.end()
    if pos < len(line) or not out:
        out.append((line[pos:], False))
    return out


_WIDTHS: dict[tuple[str, float, str, str], float] = {}
_FONTS: dict[tuple[float, str, str], Any] = {}


def _font_key(size: float) -> tuple[float, str, str]:
    """The current text font at ``size`` pt: the size and rcParams' family and first sans-serif face
    (a :class:`~matplotlib.font_manager.FontProperties` takes them when it is made)."""
    from matplotlib import rcParams

    return (size, str(rcParams["font.family"]), str(rcParams["font.sans-serif"][:1]))


def _font(size: float) -> Any:
    """The reports' text font at ``size`` pt: one object per font (matplotlib caches lookups by it),
    for measuring and drawing alike."""
    from matplotlib.font_manager import FontProperties

    key = _font_key(size)
    if key not in _FONTS:
        _FONTS[key] = FontProperties(size=size)
    return _FONTS[key]


def _plain_width(text: str, size: float) -> float:
    """The width of one line of ``text`` at ``size`` pt in the current font, inches (measured once)."""
    key = (text, *_font_key(size))
    if key not in _WIDTHS:
        fig, renderer = _probe()
        w, _, _ = renderer.get_text_width_height_descent(latin(text), _font(size), ismath=False)
        _WIDTHS[key] = float(w) / fig.dpi
    return _WIDTHS[key]


def text_width(cell: str, size: float) -> float:
    """The width of ``cell`` (its widest line, superscripts included) at ``size`` pt, inches."""
    widths = []
    for line in cell.split("\n"):
        segs = _segments(line)
        w = sum(_plain_width(t, size * SUP_SCALE if sup else size) for t, sup in segs if t)
        widths.append(w + SUP_GAP_IN * 2 * sum(sup for _, sup in segs))
    return max(widths)


# ---------------------------------------------------------------------- drawing many texts
Run = tuple[float, float, str, tuple[tuple[str, float, bool], ...]]
"""One line: x and its baseline, inches from the page's left and top; ``"left"``/``"right"`` (where x
is); its pieces (text, pt, superscript?), drawn one after the other."""


def _batch_class() -> type:
    """:class:`TextBatch`'s class, made on first use (matplotlib is imported by the reports only)."""
    from matplotlib.artist import Artist
    from matplotlib.colors import to_rgba
    from matplotlib.font_manager import FontProperties
    from matplotlib.transforms import Bbox

    class TextBatch(Artist):
        """The one-line texts of a page part drawn by one artist: a text artist each costs about 1 ms
        to write into a PDF, a table has hundreds. Each text is measured by the renderer drawing it (so
        a right-aligned number ends at its column's edge in the PDF's font too); :meth:`text_boxes` are
        their boxes, as :meth:`matplotlib.text.Text.get_window_extent` gives a text's."""

        def __init__(self, runs: Sequence[Run]) -> None:
            super().__init__()
            self.runs = list(runs)

        def placed(self, renderer: Any) -> list[tuple[float, float, str, FontProperties, Bbox]]:
            """(x, baseline y, text, font, box) of every piece, display units."""
            fig = self.figure
            assert fig is not None, "a TextBatch is drawn on a page"
            ppi, top = fig.dpi, fig.bbox.height
            out = []
            for x_in, y_in, ha, pieces in self.runs:
                sized = []
                for text, size, sup in pieces:
                    font = _font(size)
                    w, h, d = renderer.get_text_width_height_descent(latin(text), font, ismath=False)
                    la, ld = _lp(renderer, size)
                    sized.append((latin(text), font, w, max(h - d, la), max(d, ld), sup))
                gaps = SUP_GAP_IN * ppi * sum(2 for *_, sup in sized if sup)
                x = x_in * ppi - (sum(p[2] for p in sized) + gaps if ha == "right" else 0.0)
                base = top - y_in * ppi
                for k, (text, font, w, a, d, sup) in enumerate(sized):
                    x += SUP_GAP_IN * ppi if sup and k else 0.0
                    y = base + (SUP_RISE * font.get_size_in_points() / SUP_SCALE / 72.0 * ppi if sup else 0.0)
                    out.append((x, y, text, font, Bbox.from_extents(x, y - d, x + w, y + a)))
                    x += w + (SUP_GAP_IN * ppi if sup else 0.0)
            return out

        def text_boxes(self, renderer: Any) -> list[tuple[Bbox, str]]:
            return [(box, text) for _, _, text, _, box in self.placed(renderer)]

        def draw(self, renderer: Any) -> None:
            if not self.get_visible():
                return
            from matplotlib import rcParams

            gc = renderer.new_gc()
            gc.set_foreground(to_rgba(rcParams["text.color"]), isRGBA=True)
            for x, y, text, font, _ in self.placed(renderer):
                if text.strip():
                    renderer.draw_text(gc, x, y, text, font, 0.0, ismath=False)
            gc.restore()

    return TextBatch


_BATCH: list[type] = []
_LP: dict[tuple[str, float], tuple[float, float]] = {}


def _lp(renderer: Any, size: float) -> tuple[float, float]:
    """The ascent and descent of "lp" at ``size`` pt for ``renderer`` (a text's least, as in
    matplotlib's text boxes)."""
    key = (type(renderer).__name__, size)
    if key not in _LP:
        _, h, d = renderer.get_text_width_height_descent("lp", _font(size), ismath=False)
        _LP[key] = (h - d, d)
    return _LP[key]


def add_texts(fig: Figure, runs: Sequence[Run]) -> None:
    """Draw ``runs`` (one-line texts) on ``fig`` with one artist."""
    if not _BATCH:
        _BATCH.append(_batch_class())
    fig.add_artist(_BATCH[0](runs))


def _run(x_in: float, y_in: float, line: str, size: float, ha: str) -> Run:
    """One line as a :data:`Run`: ``^{…}`` pieces set as superscripts."""
    return (
        x_in,
        y_in,
        ha,
        tuple((t, size * SUP_SCALE if sup else size, sup) for t, sup in _segments(line) if t),
    )


# ---------------------------------------------------------------------- paragraphs
def paragraph_lines(text: str, size: float = PARA_PT, width_in: float = WIDTH_IN) -> list[str]:
    """``text`` wrapped to 97 % of ``width_in`` at ``size`` pt (:func:`msdata.report._layout.wrap_lines`;
    words are not broken at their hyphens, long ids anywhere)."""
    return wrap_lines(text, width_in * 0.97, size, break_on_hyphens=False) or [""]


def paragraph_height(lines: int, size: float = PARA_PT) -> float:
    """The height of ``lines`` lines of a paragraph at ``size`` pt, inches."""
    return (lines * PARA_SPACING + 0.2) * size / 72.0


def draw_lines(
    fig: Figure, top_in: float, lines: Sequence[str], size: float, *, pitch: float = PARA_SPACING
) -> None:
    """``lines`` at the left margin from ``top_in`` inches below the top, on baselines ``pitch`` font
    sizes apart (one text of several lines would space them by their glyphs' heights, unevenly)."""
    add_texts(
        fig,
        [
            _run(PAGE_MARGIN_IN, top_in + (0.95 + k * pitch) * size / 72.0, ln, size, "left")
            for k, ln in enumerate(lines)
        ],
    )


# ---------------------------------------------------------------------- tables
def _widths(header: Sequence[str], rows: Sequence[Sequence[str]], size: float) -> list[float]:
    cache: dict[str, float] = {}

    def width(s: str) -> float:
        if s not in cache:
            cache[s] = text_width(s, size)
        return cache[s]

    return [max(width(str(r[j])) for r in [header, *rows]) for j in range(len(header))]


def _total(widths: Sequence[float]) -> float:
    return sum(widths) + COL_GAP_IN * (len(widths) - 1)


def fitted(table: Table, size: float = TABLE_PT, width_in: float = WIDTH_IN) -> tuple[list[Table], float]:
    """``table`` as it fits ``width_in``: set smaller (down to ``MIN_TABLE_PT``), and when still too wide
    split into column groups, each repeating the ``keys`` columns; with the size they are set at."""
    widths = _widths(table.header, table.rows, size)
    if _total(widths) > width_in:
        smaller = max(size * 0.98 * (width_in - COL_GAP_IN * (len(widths) - 1)) / sum(widths), MIN_TABLE_PT)
        widths, size = [x * smaller / size for x in widths], smaller  # text widths scale with the size
    if _total(widths) <= width_in:
        return [table], size
    k = table.keys
    groups: list[list[int]] = [[]]
    for j in range(k, len(widths)):
        if groups[-1] and _total([widths[i] for i in (*range(k), *groups[-1], j)]) > width_in:
            groups.append([])
        groups[-1].append(j)
    parts = []
    for g in groups:
        cols = [*range(k), *g]
        parts.append(
            Table(
                tuple(table.header[c] for c in cols),
                tuple(tuple(r[c] for c in cols) for r in table.rows),
                text_cols=min(table.text_cols, len(cols)),
                keys=k,
            )
        )
    return parts, size


def _header_lines(header: Sequence[str]) -> int:
    return max((c.count("\n") + 1 for c in header), default=1)


def table_height(rows: int, size: float = TABLE_PT, header_lines: int = 2) -> float:
    """The height of a table of ``rows`` rows (and its rules), inches."""
    return (header_lines * HEADER_PITCH + (rows + 0.5) * ROW_PITCH) * size / 72.0 + 0.12


def draw_table(fig: Figure, top_in: float, table: Table, size: float = TABLE_PT) -> float:
    """``table`` on ``fig`` from ``top_in`` inches below the top of the page (at the left margin): the
    header over a rule, the rows, a rule under them; columns as wide as their widest cell. Returns where
    the next element goes, inches from the top."""
    from matplotlib.lines import Line2D

    w, h = A4
    widths = _widths(table.header, table.rows, size)
    total = _total(widths)
    pitch, hpitch = size * ROW_PITCH / 72.0, size * HEADER_PITCH / 72.0
    head = _header_lines(table.header) * hpitch
    x0 = PAGE_MARGIN_IN
    lefts = [x0 + sum(widths[:k]) + COL_GAP_IN * k for k in range(len(widths))]
    runs = []
    for j, cell in enumerate(table.header):
        numeric = j >= table.text_cols
        x = lefts[j] + widths[j] if numeric else lefts[j]
        lines = cell.split("\n")
        skip = _header_lines(table.header) - len(lines)  # a one-line header cell sits on the lower line
        for i, line in enumerate(lines):
            runs.append(
                _run(x, top_in + (skip + i + 0.8) * hpitch, line, size, "right" if numeric else "left")
            )
    for k, row in enumerate(table.rows):
        y = top_in + head + (k + 0.95) * pitch
        for j, cell in enumerate(row):
            numeric = j >= table.text_cols
            runs.append(
                _run(
                    lefts[j] + widths[j] if numeric else lefts[j],
                    y,
                    cell,
                    size,
                    "right" if numeric else "left",
                )
            )
    add_texts(fig, runs)
    bottom = top_in + head + (len(table.rows) + 0.5) * pitch
    for y in (top_in - 0.04, top_in + head + 0.03, bottom):
        fig.add_artist(
            Line2D(
                [x0 / w, (x0 + total) / w], [1 - y / h] * 2, lw=0.6, color="0.3", transform=fig.transFigure
            )
        )
    return bottom + 0.08


# ---------------------------------------------------------------------- the flow
@dataclass(frozen=True)
class _Pieces:
    """A part cut into the pieces a page break may fall between: their heights and the height a chunk
    of them adds (a table's header and rules, a paragraph's last line's descent), inches."""

    units: list[float]
    overhead: float


Placed = tuple[str, Any, float]
"""(kind, what, top inches below the text's top): ``("heading", text)`` or ``(kind, (part, i, j))``,
the pieces i…j of a part."""


@dataclass
class TextFlow:
    """Sections of typeset text (paragraphs, tables, fixed-width lines) flowing over as many A4 pages as
    they need (never a page per section): a section continued on the next page repeats its heading with
    "(continued)", a table its header."""

    title: str
    footer: str = ""
    sections: list[tuple[str, list[Part]]] = field(default_factory=list)

    def add(self, heading: str, *parts: Part | str | Sequence[str]) -> None:
        """Append a section (``heading`` may be empty): a ``str`` is a paragraph, a sequence of strings
        fixed-width lines (long ones wrapped), a :class:`Table` set to fit the page's width."""
        out: list[Part] = []
        for p in parts:
            if isinstance(p, str):
                out.append(Para(p))
            elif isinstance(p, Table):
                tables, size = fitted(p)
                out += [Table(t.header, t.rows, t.text_cols, t.keys, size) for t in tables]
            elif isinstance(p, Para | Mono):
                out.append(p)
            else:
                out.append(Mono(tuple(_mono_lines(p))))
        self.sections.append((latin(heading), out))

    def section(self, heading: str) -> list[Part]:
        """The parts of the section headed ``heading``."""
        return next(parts for h, parts in self.sections if h == latin(heading))

    def render(self, pdf: PdfPages) -> int:
        """Write the pages; returns how many. When the last page would hold only a little, the text is
        set a little tighter (at most 15 %) so that it fits on the pages before: no near-empty page."""
        pages, scale = self._paginate(1.0), 1.0
        if len(pages) > 1 and pages[-1][1] < NEAR_EMPTY_IN:
            tighter = self._paginate(1.0 / MAX_TIGHTER)
            if len(tighter) < len(pages):
                pages, scale = tighter, 1.0 / MAX_TIGHTER
        for k, (items, _) in enumerate(pages):
            title = self.title if k == 0 else f"{self.title} (continued)"
            fig, _ax = template_page(("text",), title, self.footer, lambda f: None)
            for item in items:
                _draw(fig, item, scale)
            _save(pdf, fig)
        return len(pages)

    def _paginate(self, s: float) -> list[tuple[list[Placed], float]]:
        pages: list[tuple[list[Placed], float]] = []
        items: list[Placed] = []
        y = 0.0
        for heading, parts in self.sections:
            head_h = 2 * LINE_IN * s if heading else 0.0
            first = _pieces(parts[0], s) if parts else _Pieces([], 0.0)
            if items and y + head_h + first.overhead + sum(first.units[:3]) > USABLE_IN:
                pages.append((items, y))
                items, y = [], 0.0
            if heading:
                items.append(("heading", heading, y))
                y += head_h
            for part in parts:
                pc, i = _pieces(part, s), 0
                while True:
                    k = _fitting(pc, i, USABLE_IN - y)
                    if k < min(3, len(pc.units) - i) and y > head_h:
                        pages.append((items, y))
                        items, y = (
                            ([("heading", f"{heading} (continued)", 0.0)], head_h) if heading else ([], 0.0)
                        )
                        continue
                    k = max(k, min(1, len(pc.units) - i))
                    items.append((_kind(part), (part, i, i + k), y))
                    y += pc.overhead + sum(pc.units[i : i + k]) + PART_GAP_IN * s
                    i += k
                    if i >= len(pc.units):
                        break
            y += LINE_IN * s
        if items:
            pages.append((items, y))
        return pages


def _mono_lines(lines: Sequence[str]) -> list[str]:
    out: list[str] = []
    for line in lines:
        out += wrap(line, CHARS_PER_LINE, indent="    ") if len(line) > CHARS_PER_LINE else [latin(line)]
    return out


def _kind(part: Part) -> str:
    return type(part).__name__.lower()


def _para_lines(p: Para, s: float) -> list[str]:
    return paragraph_lines(p.text, PARA_PT * s)


def _pieces(part: Part, s: float) -> _Pieces:
    if isinstance(part, Para):
        size = PARA_PT * s
        return _Pieces([size * PARA_SPACING / 72.0] * len(_para_lines(part, s)), paragraph_height(0, size))
    if isinstance(part, Mono):
        return _Pieces([LINE_IN * s] * len(part.lines), 0.0)
    size = part.size * s
    head = _header_lines(part.header) * size * HEADER_PITCH / 72.0
    return _Pieces([size * ROW_PITCH / 72.0] * len(part.rows), head + 0.5 * size * ROW_PITCH / 72.0 + 0.12)


def _fitting(pc: _Pieces, i: int, room: float) -> int:
    """How many of the pieces from ``i`` fit ``room`` inches (with the part's overhead)."""
    used, k = pc.overhead, 0
    for u in pc.units[i:]:
        if used + u > room:
            break
        used, k = used + u, k + 1
    return k


def _draw(fig: Figure, item: Placed, s: float) -> None:
    w, h = A4
    kind, what, y = item
    top = TOP_IN + y
    if kind == "heading":  # set smaller when it is wider than the page
        size = min(HEADING_PT * s, 0.97 * HEADING_PT * s * WIDTH_IN / text_width(what, HEADING_PT * s))
        fig.text(PAGE_MARGIN_IN / w, 1 - top / h, what, fontsize=size, va="top")
        return
    part, i, j = what
    if isinstance(part, Table):
        draw_table(
            fig, top + 0.04, Table(part.header, part.rows[i:j], part.text_cols, part.keys), part.size * s
        )
        return
    if isinstance(part, Para):
        draw_lines(fig, top, _para_lines(part, s)[i:j], PARA_PT * s)
        return
    w, h = A4
    text = "\n".join(part.lines[i:j])  # one text: fixed-width lines are evenly spaced by the font
    fig.text(
        PAGE_MARGIN_IN / w,
        1 - top / h,
        text,
        fontsize=TEXT_PT * s,
        va="top",
        linespacing=1.25,
        family="monospace",
    )
