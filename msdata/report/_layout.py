"""Page layout of the reports: one page size (A4 portrait), text flowing over pages, figure pages with
fixed margins in inches (so that nothing is clipped whatever the number of panels), captions, and
labels spread apart so that they never overlap.

Everything here is presentation only; the numbers come from the tables the reports read.
"""

from __future__ import annotations

import textwrap
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.backends.backend_pdf import PdfPages
    from matplotlib.figure import Figure

__all__ = [
    "A4",
    "PAGE_MARGIN_IN",
    "decimate",
    "figure_page",
    "grid_axes",
    "spread_labels",
    "template_page",
    "wrap",
]

T = TypeVar("T")

A4 = (8.27, 11.69)
"""Every page of every report: A4 portrait, inches."""

PAGE_MARGIN_IN = 0.6
TEXT_PT = 7.5
LINE_IN = TEXT_PT * 1.25 / 72.0
CHARS_PER_LINE = 116  # Courier (0.6 em a character) at 7.5 pt across A4 minus the margins
HEADING_PT = 10.5
MAX_TIGHTER = 1.15
TITLE_PT = 12.5


_ASCII = {
    "φ": "phi",
    "ω": "omega",
    "Δ": "delta",
    "δ": "delta",
    "τ": "tau",
    "≤": "<=",
    "≥": ">=",
    "≈": "~",
    "−": "-",
    "→": "->",
    "√": "sqrt",
    "≠": "!=",
    "∞": "inf",
    "μ": "µ",
    "σ": "sigma",
    "θ": "theta",
    "ψ": "psi",
    "π": "pi",
    "α": "alpha",
    "β": "beta",
    "γ": "gamma",
    "λ": "lambda",
    "ρ": "rho",
    "Ω": "Omega",
    "∫": "integral ",
    "‖": "||",
    "⁻": "-",
    "⁰": "^0",
    "⁴": "^4",
    "⁵": "^5",
}


def latin(text: str) -> str:
    """``text`` in the PDF standard fonts' WinAnsi (cp1252) encoding: symbols outside it spelled out,
    anything else left unknown shown as ``?`` (never an error)."""
    for k, v in _ASCII.items():
        if k in text:
            text = text.replace(k, v)
    return text.encode("cp1252", "replace").decode("cp1252")


def wrap(text: str, width: int = CHARS_PER_LINE, indent: str = "") -> list[str]:
    """``text`` wrapped to ``width`` characters (continuation lines indented by ``indent``)."""
    return textwrap.wrap(latin(text), width, subsequent_indent=indent, break_on_hyphens=False) or [""]


def wrap_lines(text: str, width_in: float, fontsize: float, *, break_on_hyphens: bool = True) -> list[str]:
    """``text`` wrapped into lines no wider than ``width_in`` at ``fontsize`` (Helvetica averages
    about 0.55 em a character; long ids break anywhere rather than run off the page)."""
    chars = max(int(width_in * 72.0 / (0.55 * fontsize)), 8)
    return textwrap.wrap(latin(text), chars, break_long_words=True, break_on_hyphens=break_on_hyphens)


def fit(text: str, width_in: float, fontsize: float) -> str:
    """``text`` wrapped as by :func:`wrap_lines`, its lines joined by newlines (one Text)."""
    return "\n".join(wrap_lines(text, width_in, fontsize)) or ""


def figure_page(title: str, footer: str = "") -> Figure:
    """A new A4 portrait page with ``title`` at the top and ``footer`` at the bottom."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=A4)
    FigureCanvasAgg(fig)  # a canvas to measure text on; the PDF backend draws the page
    _page_header(fig, title, footer)
    return fig


_TEMPLATES: dict[tuple[Any, ...], tuple[Figure, Any]] = {}
_KEPT: set[int] = set()


def template_page(
    key: tuple[Any, ...], title: str, footer: str, make_axes: Callable[[Figure], T]
) -> tuple[Figure, T]:
    """A page of kind ``key`` with its axes: made once per process (``make_axes(fig)``), then reused
    for every later page of that kind with its data, texts and titles cleared, so that axes and their
    ticks are not built again for every page. The page is drawn the same either way."""
    if key not in _TEMPLATES:
        fig = figure_page(title, footer)
        _TEMPLATES[key] = (fig, make_axes(fig))
        _KEPT.add(id(fig))
        return _TEMPLATES[key]
    fig, axes = _TEMPLATES[key]
    for t in [*fig.texts, *fig.lines, *fig.artists]:  # the page's own texts and rules (not its axes)
        t.remove()
    for ax in fig.axes:
        _clear(ax)
    _page_header(fig, title, footer)
    return fig, axes


def _clear(ax: Axes) -> None:
    """``ax`` as made: no data, texts, titles or labels; limits back to automatic."""
    for group in (ax.lines, ax.collections, ax.patches, ax.texts, ax.images):
        for artist in list(group):
            artist.remove()
    ax.containers.clear()
    for loc in ("left", "center", "right"):
        ax.set_title("", loc=loc)
    ax.set_xlabel("")
    ax.set_ylabel("")
    ax.set_axis_on()
    ax.relim()
    ax.set_autoscale_on(True)


def _page_header(fig: Figure, title: str, footer: str) -> None:
    w, h = A4
    size = TITLE_PT if len(title) <= 80 else HEADING_PT
    text = fit(title, w - 2 * PAGE_MARGIN_IN, size)
    if text.count("\n") > 1:  # at most two lines above the first panel
        text = fit(title[:150] + "…", w - 2 * PAGE_MARGIN_IN, 9.0)
        size = 9.0
    fig.text(PAGE_MARGIN_IN / w, 1 - 0.35 / h, text, fontsize=size, va="top")
    if footer:
        fig.text(1 - PAGE_MARGIN_IN / w, 0.3 / h, latin(footer), fontsize=6.5, ha="right", color="0.4")


def grid_axes(
    fig: Figure,
    top_in: float,
    height_in: float,
    nrows: int,
    ncols: int,
    *,
    left_in: float = 1.05,
    right_in: float = PAGE_MARGIN_IN,
    hspace_in: float = 0.55,
    wspace_in: float = 0.3,
    sharex: bool = False,
    sharey: bool | str = False,
) -> list[list[Axes]]:
    """A grid of axes in the band ``top_in`` … ``top_in + height_in`` from the top of the page.

    Margins and gaps are in inches, so the labels always have the same room (``left_in`` for two-line
    y labels, ``hspace_in`` for tick labels and an x label under each row). ``sharey="col"`` shares
    the y axis within each column, ``True`` across the whole grid. No row or no column: no axes.
    """
    if nrows < 1 or ncols < 1:
        return []
    w, h = A4
    width = (w - left_in - right_in - wspace_in * (ncols - 1)) / ncols
    height = (height_in - hspace_in * nrows) / nrows
    axes: list[list[Axes]] = []
    first: Axes | None = None
    for i in range(nrows):
        row = []
        for j in range(ncols):
            x = left_in + j * (width + wspace_in)
            y = h - top_in - (i + 1) * height - i * hspace_in
            ycol = axes[0][j] if axes and sharey == "col" else None
            ax = fig.add_axes(
                (x / w, y / h, width / w, height / h),
                sharex=first if sharex else None,
                sharey=ycol or (first if sharey is True else None),
            )
            first = first or ax
            row.append(ax)
        axes.append(row)
    return axes


CAPTION_PT = 7.0
CAPTION_SPACING = 1.5
"""Caption lines: 7 pt at 1.5 line spacing (at 1.3 the lines of a long caption touched)."""
CAPTION_CHARS = 118
"""Characters a caption line holds across the page (Helvetica at 7 pt, with room for wider fonts)."""


def caption_height(lines: int) -> float:
    """The height of a caption of ``lines`` lines, inches."""
    return lines * CAPTION_PT * CAPTION_SPACING / 72.0


def caption(fig: Figure, top_in: float, text: str, *, width: int = CAPTION_CHARS) -> float:
    """Write ``text`` wrapped under a figure band starting ``top_in`` from the top; returns the height
    used, inches."""
    w, h = A4
    lines = wrap(text, width)
    fig.text(
        PAGE_MARGIN_IN / w,
        1 - top_in / h,
        "\n".join(lines),
        fontsize=CAPTION_PT,
        va="top",
        linespacing=CAPTION_SPACING,
    )
    return caption_height(len(lines))


def decimate(n: int, max_points: int = 900) -> slice:
    """Every k-th sample so that at most ``max_points`` are drawn (the page cannot show more)."""
    step = max(1, int(np.ceil(n / max_points)))
    return slice(None, None, step)


def spread_labels(
    ax: Axes, x: float, ys: Sequence[float], labels: Sequence[str], *, fontsize: float = 6
) -> None:
    """Labels at ``x`` beside the points ``ys``, moved apart vertically so that they never overlap
    (a thin leader joins a moved label to its point)."""
    pts = [(float(y), str(lab)) for y, lab in zip(ys, labels, strict=True) if np.isfinite(y)]
    if not pts:
        return
    pts.sort()
    lo, hi = ax.get_ylim()
    bbox = ax.get_window_extent()
    height_pt = bbox.height * 72.0 / ax.figure.dpi if bbox.height else 100.0
    gap = (hi - lo) * (fontsize * 1.15) / max(height_pt, 1.0)
    placed: list[float] = []
    for y, _ in pts:
        placed.append(max(y, placed[-1] + gap) if placed else y)
    overflow = placed[-1] - (hi - gap / 2)
    if overflow > 0:  # push the stack down, keeping the gaps
        placed = [p - overflow for p in placed]
        for k in range(len(placed) - 2, -1, -1):
            placed[k] = min(placed[k], placed[k + 1] - gap)
    for (y, lab), yp in zip(pts, placed, strict=True):
        ax.annotate(
            lab,
            (x, y),
            xytext=(x + 0.12, yp),
            textcoords="data",
            fontsize=fontsize,
            color="0.35",
            va="center",
            annotation_clip=False,
            arrowprops={"arrowstyle": "-", "color": "0.7", "lw": 0.4} if abs(yp - y) > gap / 4 else None,
        )


def _save(pdf: PdfPages, fig: Any) -> None:
    """Write ``fig`` as the next page (a template page is kept for the next page of its kind)."""
    pdf.savefig(fig)
    if id(fig) not in _KEPT:
        fig.clf()
