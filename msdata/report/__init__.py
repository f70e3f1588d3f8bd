"""PDF reports from the outputs of ``msdata run``: one per participant and one for the group.

The reports read only what the run wrote (``metrics.parquet``, ``stats.parquet``,
``signals/<drive>/run<k>_<role>.parquet``, ``findings.csv``, ``alignment.csv``, ``provenance.json``),
so ``msdata report`` regenerates them without recomputing anything. PDFs are deterministic (no
creation date; fonts embedded as TrueType so that their text can be extracted and searched) and
written atomically.

Sign conventions on every axis: vehicle and head axes x forward, y left, z up; lateral acceleration
a_y > 0 points left (toward the centre of a left turn); roll φ > 0 is right-hand about +x (right side
down). A passive (compliant) head therefore correlates positively with a_y, a driver tilting toward the
curve centre negatively.
"""

from __future__ import annotations

from msdata.report._figures import (
    ROLE_COLORS,
    plot_condition_timeseries,
    plot_misc_ratings,
    plot_msi_courses,
    plot_param_comparison,
    plot_role_comparison,
    plot_roll_scatter,
    plot_run_timeseries,
)
from msdata.report._pdf import Outputs, load_outputs, write_group_report, write_participant_report

__all__ = [
    "ROLE_COLORS",
    "Outputs",
    "load_outputs",
    "plot_condition_timeseries",
    "plot_misc_ratings",
    "plot_msi_courses",
    "plot_param_comparison",
    "plot_role_comparison",
    "plot_roll_scatter",
    "plot_run_timeseries",
    "write_group_report",
    "write_participant_report",
]
