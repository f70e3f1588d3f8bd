"""PDF reports from the outputs of ``msdata run``: one per participant and one for the group.

The reports read only what the run wrote (``metrics.parquet``, ``drives.parquet``, ``stats.parquet``,
``signals/<drive>/run<k>_<role>.parquet``, ``signals/<drive>/drive_<role>.parquet``, ``findings.csv``,
``alignment.csv``, ``provenance.json``), through the column names of :mod:`msdata.schema`,
so ``msdata report`` regenerates them without recomputing anything. PDFs are deterministic (no
creation date; fonts embedded as TrueType so that their text can be extracted and searched) and
written atomically. Every page is A4 portrait.

Sign conventions on every axis: vehicle and head axes x forward, y left, z up; lateral acceleration
a_y > 0 points left (toward the centre of a left turn); roll φ > 0 is right-hand about +x (right side
down). A passive (compliant) head therefore correlates positively with a_y, a driver tilting toward the
curve centre negatively.
"""

from __future__ import annotations

from msdata.report._figures import (
    ROLE_COLORS,
    metric_label,
    plot_condition_timeseries,
    plot_misc_ratings,
    plot_msi_courses,
    plot_param_comparison,
    plot_role_comparison,
    plot_roll_scatter,
)
from msdata.report._group import write_group_report
from msdata.report._participant import write_participant_report
from msdata.report._pdf import Outputs, load_outputs, warm_up
from msdata.report._recording import (
    PANELS,
    QUANTITY_PANELS,
    QUIET_FOR_A_RECORDING,
    missing_panels,
    missing_reasons,
    plot_recording,
    write_recording_figure,
)

__all__ = [
    "PANELS",
    "QUANTITY_PANELS",
    "QUIET_FOR_A_RECORDING",
    "ROLE_COLORS",
    "Outputs",
    "load_outputs",
    "metric_label",
    "missing_panels",
    "missing_reasons",
    "plot_condition_timeseries",
    "plot_misc_ratings",
    "plot_msi_courses",
    "plot_param_comparison",
    "plot_recording",
    "plot_role_comparison",
    "plot_roll_scatter",
    "warm_up",
    "write_group_report",
    "write_participant_report",
    "write_recording_figure",
]
