"""How msdata run and the group report present the statistics (issue 21): Holm on by default, the exact p
beside the normal p, signed z with wording that matches it, who was dropped, the pairing, one mean per
quantity over the participants, and console columns that do not shift. Built on the hand-made tables of
``test_stats_session`` (expected values from the design, by hand)."""

from __future__ import annotations

import re
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pandas as pd
import pytest
from test_stats_session import (
    IDS,
    REASON,
    ROLL,
    SLALOM,
    build_exposures,
    build_metrics,
    mark_unsound,
)

from msdata.errors import Finding
from msdata.report import _group
from msdata.report._group import STATS_INTRO, _text
from msdata.report._pdf import Outputs, choices_line
from msdata.report._typeset import Para, Table, TextFlow
from msdata.runner import RunOutcome, _findings_table, _statistics, statistics_choices, summary_text
from msdata.schema import MSI_BY_ROLE, RMS_HEAD_ROLL_DEMEANED_DEG, msi_column
from msdata.stats import session_comparisons

SESSION = SimpleNamespace(
    analysis=SimpleNamespace(msi_quantity="slalom_peak", role_pairing="participant", stats_unsound="exclude"),
    head_roll_rms="demeaned",
)
LONG = "a_parameter_set_with_a_very_long_name"


@pytest.fixture(scope="module")
def tables() -> tuple[pd.DataFrame, pd.DataFrame]:
    return mark_unsound(build_metrics()), mark_unsound(build_exposures())


@pytest.fixture(scope="module")
def run_stats(tables: tuple[pd.DataFrame, pd.DataFrame]) -> tuple[pd.DataFrame, list[Finding]]:
    metrics, exposures = tables
    return _statistics(metrics, exposures, SESSION, None)


# ---------------------------------------------------------------------------------------- runner
def test_msdata_run_statistics_have_holm_pairing_and_sound_inputs(
    tables: tuple[pd.DataFrame, pd.DataFrame], run_stats: tuple[pd.DataFrame, list[Finding]]
) -> None:
    assert statistics_choices(SESSION) == {  # type: ignore[arg-type]
        "msi_quantity": "slalom_peak",
        "head_roll_rms": "demeaned",
        "pairing": "participant",
        "include_unsound": False,
        "holm": True,
    }
    stats, _ = run_stats
    metrics, exposures = tables
    direct, _ = session_comparisons(metrics, exposures, holm=True)
    pd.testing.assert_frame_equal(stats, direct)
    assert {"p_holm", "p_exact_holm"} <= set(stats.columns) and stats["p_holm"].notna().all()
    assert set(stats["pairing"]) == {"participant", "participant/role"}
    row = stats[(stats.family == "head_roll_by_role") & (stats.condition == "hard")].iloc[0]
    assert row["dropped"] == f"P3 ({REASON}), P4 ({REASON})" and row["n"] == 4


def test_an_exposures_table_with_two_rows_for_a_cell_is_a_critical_finding(
    tables: tuple[pd.DataFrame, pd.DataFrame],
) -> None:
    metrics, exposures = tables
    doubled = pd.concat([exposures, exposures.iloc[[0]]], ignore_index=True)
    stats, findings = _statistics(metrics, doubled, SESSION, None)
    assert not len(stats)
    assert [(f.severity, f.code) for f in findings] == [("critical", "statistics_failed")]
    assert "P1/mild/driver: 2 rows (P1-mild-driver, P1-mild-driver)" in findings[0].message


def _outcome(metrics: pd.DataFrame, stats: pd.DataFrame, exposures: pd.DataFrame | None) -> RunOutcome:
    out = RunOutcome(Path("o"), metrics, stats, _findings_table([], Path("/")), pd.DataFrame())
    if exposures is not None:
        out.exposures = exposures  # type: ignore[attr-defined]  # the runner's exposures table (issue 21)
    return out


def _stat_lines(text: str) -> list[str]:
    block = text[text.index("Wilcoxon signed-rank") :].split("\n\n", maxsplit=1)[0].splitlines()
    return [ln for ln in block[2:] if ln.strip()]


def test_console_summary_columns_exact_p_and_means(
    tables: tuple[pd.DataFrame, pd.DataFrame], run_stats: tuple[pd.DataFrame, list[Finding]]
) -> None:
    metrics, exposures = tables
    long_col = msi_column("slalom_peak", LONG)
    exposures = exposures.assign(**{long_col: exposures[msi_column("slalom_peak", "wada2018")] * 1.1})
    stats, _ = session_comparisons(metrics, exposures, holm=True)
    text = summary_text(_outcome(metrics, stats, exposures))
    lines = _stat_lines(text)
    assert len(lines) == len(stats)
    # the result column starts at the same place on every line, however long the metric name
    starts = {ln.index(" z = ") for ln in lines}
    assert len(starts) == 1, starts
    assert any(long_col in ln for ln in lines)
    for ln, (_, row) in zip(lines, stats.iterrows(), strict=True):
        assert ln.endswith(row["text"])
        assert re.search(r"p = 0\.\d{3}, exact p (=|<) 0\.\d{3}", ln)  # the exact p beside the normal p
    assert "(disagrees with p at alpha = 0.05)" in text  # the MSI mild design: p = 0.046, exact 0.0625
    assert not re.search(r"p = 0\.000", text)
    # one mean per quantity, over the participants (P3 and P4 hard left out: their drive is unsound)
    head = text[text.index("means over participants, each the mean over their runs") :]
    table = head.split("\n\n")[0]
    hard_driver = next(ln for ln in table.splitlines() if ln.split()[:2] == ["hard", "driver"])
    expected = np.mean(ROLL[("driver", "hard")][[0, 1, 3, 4, 5]])
    assert f"{expected:.3g}" in hard_driver.split()
    assert "cells from drives with a critical finding left out" in head
    msi = text[text.index("MSI slalom peak [%], means over participants (each one exposure)") :]
    mild_passenger = next(ln for ln in msi.splitlines() if ln.split()[:2] == ["mild", "passenger"])
    assert f"{np.mean(SLALOM['wada2018'][('passenger', 'mild')]):.3g}" in mild_passenger.split()
    # the driver-gain set is a model of drivers: no passenger mean for it
    header = msi.splitlines()[1].split()
    assert mild_passenger.split()[header.index(msi_column("slalom_peak", "wada2018_driver"))] == "-"
    assert "means over drives" not in text and "means over runs" not in text


def test_console_summary_without_an_exposures_table(tables: tuple[pd.DataFrame, pd.DataFrame]) -> None:
    metrics, _ = tables
    stats, _ = session_comparisons(metrics, None, msi_quantity="run_peak", holm=True)
    text = summary_text(_outcome(metrics, stats, None))
    assert "MSI run peak [%], means over participants (each the mean over their runs)" in text
    assert len({ln.index(" z = ") for ln in _stat_lines(text)}) == 1


# ---------------------------------------------------------------------------------------- group report
def _outputs(metrics: pd.DataFrame, stats: pd.DataFrame, exposures: pd.DataFrame | None) -> Outputs:
    conf = statistics_choices(SESSION)  # type: ignore[arg-type]
    o = Outputs(
        out_dir=Path("o"),
        metrics=metrics,
        stats=stats,
        findings=pd.DataFrame(),
        alignment=pd.DataFrame(),
        provenance={"session": {"name": "hand"}, "configuration": conf},
    )
    if exposures is not None:
        o.exposures = exposures  # type: ignore[attr-defined]
    return o


def test_group_report_test_listing(
    tables: tuple[pd.DataFrame, pd.DataFrame], run_stats: tuple[pd.DataFrame, list[Finding]]
) -> None:
    metrics, exposures = tables
    stats, _ = run_stats
    entries = _group.test_entries(_outputs(metrics, stats, exposures))
    titles = [title for title, _ in entries if title]  # one entry per test, in the table's order
    assert len(titles) == len(stats)
    for title, fam, metric in zip(titles, stats["family"], stats["metric"], strict=True):
        assert title.endswith(f" ({fam}, {metric})")
    details = [d for _, ds in entries for d in ds]
    flat = "\n".join(details)
    for t in stats["text"]:
        assert t in details
    assert f"dropped: P3 ({REASON}), P4 ({REASON})" in flat
    assert "dropped: nobody" in flat  # the mild comparisons
    assert f"paired by participant: {', '.join(IDS)}" in flat
    assert "paired by participant/role: P1/driver" in flat
    assert "FLAG: the exact p and the normal approximation disagree at alpha" in flat
    assert not re.search(r"p = 0\.000", flat)
    # the wording agrees with the printing: z > 0 means the first-named is higher, printed with its sign
    assert "z > 0 when the first-named group tends to exceed the second" in STATS_INTRO
    mild = stats[(stats.family == MSI_BY_ROLE) & (stats.condition == "mild")].iloc[0]
    assert mild["z"] < 0 and mild["text"].startswith(f"z = {mild['z']:.2f} (driver < passenger)")


def _row(parts: list[Any], condition: str, role: str) -> dict[str, str]:
    """The cells (by header) of the row of ``condition`` and ``role`` in the section's one table."""
    (table,) = [p for p in parts if isinstance(p, Table)]
    (row,) = [r for r in table.rows if r[:2] == (condition, role)]
    return dict(zip(table.header, row, strict=True))


def test_group_report_gives_one_mean_per_quantity(
    tables: tuple[pd.DataFrame, pd.DataFrame], run_stats: tuple[pd.DataFrame, list[Finding]]
) -> None:
    metrics, exposures = tables
    stats, _ = run_stats
    flow = TextFlow("t")
    _text(_outputs(metrics, stats, exposures), flow)
    headings = [h for h, _ in flow.sections]
    assert not any("over drives" in h for h in headings)
    motion = flow.section("Means over participants (each participant's mean over their runs)")
    exposure = flow.section("Predicted MSI per exposure [%], means over participants (one exposure each)")
    roll = _row(motion, "hard", "driver")
    # n = 5 drivers (P3 left out), the roll mean over them
    assert roll["n"] == "5"
    assert f"{np.mean(ROLL[('driver', 'hard')][[0, 1, 3, 4, 5]]):.2f}" in roll.values()
    said = " ".join(p.text for p in motion if isinstance(p, Para))
    assert "2 participant × condition × role cells from drives with a critical finding left out" in said
    msi = _row(exposure, "mild", "passenger")
    assert msi["slalom peak\nwada2018"] == f"{np.mean(SLALOM['wada2018'][('passenger', 'mild')]):.4g}"
    # the statistics compare the same number (every mild pair is complete)
    row = stats[(stats.family == MSI_BY_ROLE) & (stats.condition == "mild")].iloc[0]
    assert row["mean_y"] == pytest.approx(np.mean(SLALOM["wada2018"][("passenger", "mild")]))
    assert RMS_HEAD_ROLL_DEMEANED_DEG in choices_line(_outputs(metrics, stats, exposures))


def test_choices_line_names_the_quantity_an_alias_stands_for(
    tables: tuple[pd.DataFrame, pd.DataFrame],
) -> None:
    metrics, _ = tables
    o = _outputs(metrics, pd.DataFrame(), None)
    o.provenance["configuration"]["msi_quantity"] = "drive_peak"
    line = choices_line(o)
    assert "msi_exposure_peak_pct__<set> (msi_quantity = 'drive_peak', i.e. 'exposure_peak')" in line
    assert "paired by participant" in line and "Holm" in line and "left out" in line


def test_console_summary_says_when_no_comparison_could_run(tables: tuple[pd.DataFrame, pd.DataFrame]) -> None:
    metrics, _ = tables
    text = summary_text(_outcome(metrics, pd.DataFrame(), None))
    assert "Wilcoxon signed-rank" in text and "no comparison could be computed (the findings say why)" in text


def test_participant_means_say_which_cells_the_statistics_use(
    tables: tuple[pd.DataFrame, pd.DataFrame], run_stats: tuple[pd.DataFrame, list[Finding]]
) -> None:
    """P3's hard drive as driver had a critical finding: the participant report's means over runs still
    show that cell (the participant's own value) but say the statistics leave it out, and why; the
    other cells are the ones the group means average."""
    from msdata.report._participant import _text as participant_text

    metrics, _ = tables
    stats, _ = run_stats
    flow = TextFlow("t")
    mine = metrics[metrics["participant"] == "P3"]
    participant_text(_outputs(metrics, stats, None), "P3", mine, flow)
    parts = flow.section("Means over runs")
    rows = {
        (c, r): _row(parts, c, r) for c, r in [("hard", "driver"), ("hard", "passenger"), ("mild", "driver")]
    }
    assert rows["hard", "driver"]["in the\nstatistics"] == "no"
    assert rows["hard", "passenger"]["in the\nstatistics"] == "yes"
    assert rows["mild", "driver"]["in the\nstatistics"] == "yes"
    hard = mine[(mine["condition"] == "hard") & (mine["role"] == "driver")]
    header = "RMS about the\nrun mean [deg]"
    assert rows["hard", "driver"][header] == f"{hard[RMS_HEAD_ROLL_DEMEANED_DEG].mean():.2f}"
    said = [p.text for p in parts if isinstance(p, Para)]
    assert f"Left out of the statistics: hard as driver ({REASON})." in said
    assert not any("as passenger (" in t for t in said)


def test_reports_show_a_driver_model_for_drivers_only(
    tables: tuple[pd.DataFrame, pd.DataFrame], run_stats: tuple[pd.DataFrame, list[Finding]]
) -> None:
    """wada2018_driver models a driver (msdata.svc.DRIVER_GAIN_SETS): the statistics and the group
    report's means leave it out for passengers, and so do the participant report's MSI tables ("-",
    with a sentence saying why) and the group report's driver-vs-passenger figures (its drivers are in
    the parameter-set comparison)."""
    from msdata.report._participant import _text as participant_text

    metrics, exposures = tables
    metrics = metrics.assign(msi_peak_pct__wada2018_driver=0.5 * metrics["msi_peak_pct__wada2018"])
    stats, _ = run_stats
    o = _outputs(metrics, stats, exposures)
    assert o.params == ["wada2018", "wada2018_driver"]
    flow = TextFlow("t")
    participant_text(o, "P1", metrics[metrics["participant"] == "P1"], flow)
    parts = flow.section("Predicted MSI per exposure (this participant in a condition and role) [%]")
    mine = exposures[exposures["participant"] == "P1"].set_index(["condition", "role"])
    for cond in ("mild", "hard"):
        driver, passenger = _row(parts, cond, "driver"), _row(parts, cond, "passenger")
        assert passenger["slalom peak\nwada2018_driver"] == "-"
        assert passenger["slalom peak\nwada2018"] != "-"
        value = mine.loc[(cond, "driver"), "msi_slalom_peak_pct__wada2018_driver"]
        assert driver["slalom peak\nwada2018_driver"] == _pdf_cell(value)
    assert "wada2018_driver: a model of a driver, shown for drivers only." in [
        p.text for p in parts if isinstance(p, Para)
    ]
    titles = [b.title for b in _group._blocks(o)]
    assert any(t.startswith("Fig. 12") and t.endswith("(wada2018)") for t in titles)
    assert not any(t.startswith("Fig. 12") and "wada2018_driver" in t for t in titles)
    assert "Drivers' predicted MSI under the parameter sets (paper §4.2.3)" in titles


def _pdf_cell(value: float) -> str:
    """A cell as the reports print an MSI (4 significant digits)."""
    from msdata.report._pdf import _cell

    return _cell(value, -4)
