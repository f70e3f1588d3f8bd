"""The PDF reports as a supervisor reads them: for the bundled session and for sessions with one
condition, one role, unpaired participants, long ids and many participants. Checked with pypdf (page
sizes, every page's text, the MSI quantity on the axis, who was dropped) and, while the pages are
drawn, every text's box (inside the page, no two overlapping)."""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from matplotlib.text import Text
from sessions import make_session

from msdata import report
from msdata.report import _layout, _typeset
from msdata.runner import RunConfig, run_session, sample_session_path

pypdf = pytest.importorskip("pypdf")

SAMPLE = sample_session_path()
A4_PT = (595, 842)


# ---------------------------------------------------------------------- helpers
def pages(path: Path) -> tuple[list[tuple[int, int]], list[str]]:
    reader = pypdf.PdfReader(str(path))
    sizes = [(round(float(p.mediabox.width)), round(float(p.mediabox.height))) for p in reader.pages]
    return sizes, [p.extract_text() or "" for p in reader.pages]


def flat(text: str) -> str:
    return re.sub(r"\s+", " ", text)


TOUCH_PX = 0.5
"""Two texts closer than this (at 100 dpi, each side) touch: a problem like an overlap."""
MIN_SPACING = 1.35
"""The least line spacing of a text of three lines or more in a proportional font (captions,
paragraphs): at 1.3 the lines of a caption touched."""


class LayoutProblems:
    """Collects, for every page drawn, the texts outside the page, the pairs that overlap or touch, and
    the captions and paragraphs set so tight that their lines touch."""

    def __init__(self) -> None:
        self.problems: list[str] = []
        self.pages = 0

    def check(self, fig: Any) -> None:
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        page = fig.bbox
        boxes = []
        for t in self.drawn_texts(fig):
            bb = Text.get_window_extent(t, renderer)  # the text alone (not an annotation's leader)
            if bb.width == 0:
                continue
            if bb.x0 < page.x0 - 1 or bb.x1 > page.x1 + 1 or bb.y0 < page.y0 - 1 or bb.y1 > page.y1 + 1:
                self.problems.append(f"page {self.pages + 1}: {t.get_text()!r} outside the page")
            boxes.append((bb.padded(TOUCH_PX), t.get_text()))
            lines = t.get_text().count("\n") + 1
            mono = "monospace" in t.get_fontfamily() or "Courier" in t.get_fontfamily()
            spacing = t.get_linespacing()  # "normal" (the font's own) for titles; captions set theirs
            if lines >= 3 and not mono and isinstance(spacing, float | int) and spacing < MIN_SPACING:
                self.problems.append(f"page {self.pages + 1}: lines of {t.get_text()[:40]!r} touch")
        for a in fig.artists:  # the reports' text batches (many one-line texts drawn by one artist)
            for bb, text in a.text_boxes(renderer) if hasattr(a, "text_boxes") else []:
                if bb.x0 < page.x0 - 1 or bb.x1 > page.x1 + 1 or bb.y0 < page.y0 - 1 or bb.y1 > page.y1 + 1:
                    self.problems.append(f"page {self.pages + 1}: {text!r} outside the page")
                boxes.append((bb.padded(TOUCH_PX), text))
        for i in range(len(boxes)):
            for j in range(i + 1, len(boxes)):
                if boxes[i][0].overlaps(boxes[j][0]):
                    self.problems.append(f"page {self.pages + 1}: {boxes[i][1]!r} touches {boxes[j][1]!r}")
        self.pages += 1

    @staticmethod
    def drawn_texts(fig: Any) -> list[Any]:
        """The texts drawn: every visible text artist, tick labels only of the ticks in view. Measured
        with Agg (DejaVu Sans, a little wider than the PDF's Helvetica: on the safe side)."""
        ticks = set()
        drawn = []
        for ax in fig.axes:
            for axis in (ax.xaxis, ax.yaxis):
                ticks |= {
                    id(x)
                    for t in axis.get_major_ticks() + axis.get_minor_ticks()
                    for x in (t.label1, t.label2)
                }
                if not ax.axison:  # an unused panel: nothing of its axes is drawn
                    continue
                for tick in axis._update_ticks():  # the ticks within the view limits
                    drawn += [x for x in (tick.label1, tick.label2) if x.get_visible()]
        for t in fig.findobj(Text):
            if id(t) not in ticks and t.get_visible():
                drawn.append(t)
        return [t for t in drawn if t.get_text().strip()]


@pytest.fixture
def layout(monkeypatch: pytest.MonkeyPatch) -> Iterator[LayoutProblems]:
    probe = LayoutProblems()
    original = _layout._save

    def save(pdf: Any, fig: Any) -> None:
        probe.check(fig)
        original(pdf, fig)

    for mod in ("_layout", "_typeset", "_participant", "_group"):
        monkeypatch.setattr(f"msdata.report.{mod}._save", save)
    yield probe


def test_the_layout_probe_sees_overlaps_and_clipping() -> None:
    fig = _layout.figure_page("a title")
    fig.text(0.1, 0.5, "some words here")
    fig.text(0.11, 0.5, "other words here")
    fig.text(0.98, 0.2, "beyond the right edge")
    probe = LayoutProblems()
    probe.check(fig)
    assert any("touches" in p for p in probe.problems)
    assert any("outside the page" in p for p in probe.problems)


def run(session: Path, out: Path) -> Path:
    run_session(
        RunConfig(session=session, out_dir=out, jobs=1, reports=False, command_line=("msdata", "run"))
    )
    return out


def check_pdf(path: Path, must: list[str]) -> str:
    sizes, texts = pages(path)
    assert set(sizes) == {A4_PT}, sizes  # one page size, A4 portrait
    for k, t in enumerate(texts):  # every page has its text (a title and a footer at least)
        assert len(t.strip()) > 40 and "msdata" in t, (path.name, k)
        # no near-empty page: a text page continued for a few lines is set tighter instead
        assert len([ln for ln in t.splitlines() if ln.strip()]) >= 10, (path.name, k, t[:200])
    text = flat("\n".join(texts))
    for m in must:
        assert m in text, (path.name, m)
    return text


# ---------------------------------------------------------------------- the sessions
@pytest.fixture(scope="module")
def bundled(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return run(SAMPLE, tmp_path_factory.mktemp("bundled") / "out")


@pytest.fixture(scope="module")
def unpaired(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One condition; P01 only drives, P05 only rides: both dropped from the role tests (n = 3)."""
    root = tmp_path_factory.mktemp("unpaired")
    session = make_session(root / "session", ["P01-mild", "P02-mild", "P03-mild", "P04-mild"])
    return run(session, root / "out")


LONG_DRIVE = "P01-mild-2018-06-12-morning-session-pylon-slalom-course-A-first-attempt"
LONG_PERSON = "participant-with-a-rather-long-identifier-01"


@pytest.fixture(scope="module")
def long_ids(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("long")
    session = make_session(
        root / "session",
        ["P01-mild", "P02-mild"],
        rename={"P01-mild": LONG_DRIVE, "P01": LONG_PERSON},
    )
    text = (session / "session.toml").read_text(encoding="utf-8")
    # the renamed drive keeps reading the files of P01-mild
    assert f'id = "{LONG_DRIVE}"' in text and "raw/P01-mild/" in text
    return run(session, root / "out")


def test_bundled_session_reports(bundled: Path, layout: LayoutProblems) -> None:
    group = report.write_group_report(bundled)
    text = check_pdf(
        group,
        [
            "Fig. 10",
            "Fig. 11",
            "Fig. 12",
            "msi_slalom_peak_pct__wada2018",  # the statistics' MSI quantity, named on the axis
            "mean ± SD",
            "dropped: nobody",
            "Data-quality findings, per code",
        ],
    )
    # conditions in the statistics' order (mild before hard) in the text, the tables and the figures
    assert re.search(r"Runs last mild [0-9.]+ s, hard [0-9.]+ s", text)
    stats = pd.read_parquet(bundled / "stats.parquet")
    for t in stats["text"]:
        assert t in text
    # findings per code, once each, with their count
    findings = pd.read_csv(bundled / "findings.csv")
    for code, n in findings["code"].value_counts().items():
        assert f"{code} × {n}" in text
    assert "INFO runs_detected" in text and text.count("runs_detected ×") == 1
    metrics = pd.read_parquet(bundled / "metrics.parquet")
    for pid in sorted(metrics["participant"].unique()):
        path = report.write_participant_report(bundled, pid)
        ptext = check_pdf(
            path, [f"Participant {pid}", "run 1", "right side down", "Provenance", "Slalom MSI", "per drive"]
        )
        # the slalom MSI peaks of the participant's exposures are marked (3 significant digits)
        exposures = pd.read_parquet(bundled / "exposures.parquet")
        for v in exposures.loc[exposures.participant == pid, "msi_slalom_peak_pct__wada2018"]:
            assert f"{v:#.3g} %" in ptext
    assert not layout.problems, layout.problems[:10]


def test_findings_are_only_the_participants_own(bundled: Path) -> None:
    path = report.write_participant_report(bundled, "P01")
    text = flat("\n".join(pages(path)[1]))
    metrics = pd.read_parquet(bundled / "metrics.parquet")
    mine = metrics.loc[metrics.participant == "P01", ["drive", "role"]].drop_duplicates()
    other = {"driver": "passenger", "passenger": "driver"}
    section = text[text.index("Data-quality findings") : text.index("Provenance")]
    for drive, role in mine.itertuples(index=False):
        # the other occupant's head sensors in P01's drives are not P01's findings
        assert f"{drive} head_orientation[{other[role]}]" not in section
    assert "P02-mild" not in section  # a drive P01 was not in


def test_one_condition_one_role_and_dropped_participants(unpaired: Path, layout: LayoutProblems) -> None:
    group = report.write_group_report(unpaired)
    text = check_pdf(
        group, ["P01 (no passenger)", "P05 (no driver)", "n = 3 < 5", "msi_slalom_peak_pct__wada2018"]
    )
    assert "FLAG" in text
    # a one-role participant's report has its pages and says which role is missing
    p01 = check_pdf(
        report.write_participant_report(unpaired, "P01"), ["Drives as passenger: none", "as passenger: no"]
    )
    assert "mild" in p01
    check_pdf(report.write_participant_report(unpaired, "P05"), ["Drives as driver: none"])
    assert not layout.problems, layout.problems[:10]


def test_long_ids_fit_the_page(long_ids: Path, layout: LayoutProblems) -> None:
    check_pdf(report.write_group_report(long_ids), [LONG_DRIVE])
    path = report.write_participant_report(long_ids, LONG_PERSON)
    check_pdf(path, [LONG_DRIVE])
    assert not layout.problems, layout.problems[:10]
    # every line is wrapped: tables to 116 characters of Courier, captions to 125 of Helvetica
    _, texts = pages(path)
    assert max(len(line) for t in texts for line in t.splitlines()) <= 125


def synthetic_outputs(out: Path, n_people: int, conditions: list[str]) -> report.Outputs:
    """Tables of a made-up session: many participants, several conditions (the reports read tables
    only, so no recording is needed for the group report's layout)."""
    rng = np.random.default_rng(0)
    rows, drows, erows = [], [], []
    for k in range(n_people):
        pid = f"S{k + 1:02d}"
        for cond in conditions:
            for role in ("driver", "passenger"):
                drive = f"{pid}-{cond}-{role}"
                drows.append(
                    {"drive": drive, "condition": cond, "role": role, "participant": pid, "duration_s": 90.0,
                     "rest_s": 1500.0, "msi_drive_peak_pct__wada2018": rng.uniform(0.5, 2.0),
                     "msi_drive_end_pct__wada2018": rng.uniform(0.0, 0.2)}
                )  # fmt: skip
                erows.append(
                    {"exposure": drive, "drives": drive, "condition": cond, "role": role, "participant": pid,
                     "duration_s": 90.0, "rest_s": 1500.0, "sound": True, "unsound_reason": "",
                     "msi_slalom_peak_pct__wada2018": rng.uniform(0.05, 0.3),
                     "msi_exposure_peak_pct__wada2018": rng.uniform(0.5, 2.0)}
                )  # fmt: skip
                for run_no in (1, 2):
                    rows.append(
                        {"drive": drive, "condition": cond, "run": run_no, "role": role, "participant": pid,
                         "duration_s": 14.0, "rms_head_roll_deg": rng.uniform(1, 4),
                         "rms_head_roll_demeaned_deg": rng.uniform(1, 4),
                         "corr_lat_acc_head_roll": rng.uniform(-1, 1),
                         "msi_end_pct__wada2018": 1e-4, "msi_peak_pct__wada2018": 0.05}
                    )  # fmt: skip
    findings = pd.DataFrame(
        [{"severity": "warning", "code": f"code_{i % 7}", "message": f"finding {i}",
          "drive": f"S01-{conditions[0]}-driver", "stream": "vehicle_imu", "run": pd.NA, "role": None,
          "count": 1, "source": "x"} for i in range(300)]
    )  # fmt: skip
    return report.Outputs(
        out_dir=out,
        metrics=pd.DataFrame(rows),
        stats=pd.DataFrame(),
        findings=findings,
        alignment=pd.DataFrame(),
        provenance={"msdata_version": "test", "session": {"name": "many"}, "configuration": {}},
        drives=pd.DataFrame(drows),
        exposures=pd.DataFrame(erows),
    )


def test_many_participants_conditions_and_findings(tmp_path: Path, layout: LayoutProblems) -> None:
    out = synthetic_outputs(tmp_path, 24, ["mild", "hard", "wet", "night"])
    text = check_pdf(report.write_group_report(tmp_path, outputs=out), ["code_0 × 43", "night"])
    assert "no statistics" in text
    assert not layout.problems, layout.problems[:10]


def test_text_flow_avoids_a_near_empty_last_page(tmp_path: Path) -> None:
    from matplotlib.backends.backend_pdf import PdfPages

    usable = int(_typeset.USABLE_IN / _layout.LINE_IN)

    def render(n_lines: int) -> int:
        flow = _typeset.TextFlow("flow test", "msdata test")
        flow.add("Section", [f"line {k}" for k in range(n_lines)])
        with PdfPages(tmp_path / f"flow{n_lines}.pdf") as pdf:
            return flow.render(pdf)

    assert render(usable - 10) == 1
    assert render(usable) == 1  # a few lines over: set tighter on one page
    assert render(2 * usable) == 2  # the few lines left for a third page are absorbed
    assert render(5 * usable // 2) == 3  # half a page left: a third page, at the normal size
    sizes, texts = pages(tmp_path / f"flow{usable}.pdf")
    assert f"line {usable - 1}" in texts[0] and sizes == [A4_PT]


def test_a_long_table_continues_with_its_header(tmp_path: Path, layout: LayoutProblems) -> None:
    """A table longer than a page breaks between rows, the header repeated on the next page; a table
    wider than the page is split into column groups, each repeating the key columns; a unit's
    superscript is drawn raised beside it (texts' boxes apart)."""
    from matplotlib.backends.backend_pdf import PdfPages

    header = ("drive", "role", *(f"quantity {k}\n[m/s^{{1.5}}]" for k in range(14)))
    rows = tuple((f"D{i:03d}", "driver", *(f"{i * k / 7:.3f}" for k in range(14))) for i in range(90))
    flow = _typeset.TextFlow("table test", "msdata test")
    flow.add("Runs", "A paragraph before the table.", _typeset.Table(header, rows, text_cols=2, keys=2))
    (first, *more) = [t for t in flow.section("Runs") if isinstance(t, _typeset.Table)]
    assert more and all(t.header[:2] == ("drive", "role") for t in [first, *more])
    assert sum(len(t.header) - 2 for t in [first, *more]) == 14  # every column once
    with PdfPages(tmp_path / "table.pdf") as pdf:
        n = flow.render(pdf)
    _, texts = pages(tmp_path / "table.pdf")
    assert n == len(texts) >= 2
    for i in (0, 45, 89):  # every row is printed in every column group
        assert flat("\n".join(texts)).count(f"D{i:03d} driver") == 1 + len(more)
    assert all("quantity" in t for t in texts)  # the header on every page
    assert not layout.problems, layout.problems[:10]


def test_symbols_print_in_the_standard_fonts() -> None:
    """The reports use the PDF standard fonts (WinAnsi): every symbol msdata's texts use is spelled
    out rather than shown as '?'."""
    from msdata.report._layout import latin

    text = "x ≠ y, ≤ ≥ ≈ − → √ ∞ φ ω Δ δ τ μ σ θ ψ π α β γ λ ρ Ω ∫ ‖ m/s² ° ± × … –"
    assert "?" not in latin(text)
    assert latin("x ≠ y") == "x != y" and latin("m/s²") == "m/s²"
