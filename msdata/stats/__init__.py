"""Wilcoxon signed-rank statistics with effect sizes, and the paper's group comparisons.

- :func:`wilcoxon`: one paired test as a one-row tidy DataFrame (z, p, exact p, r, RBC, CLES ...), in
  the paper's convention (zeros dropped, tie-corrected normal approximation, no continuity
  correction).
- :func:`format_result`: the paper's text, ``z = 2.20, n = 6, ties = 0, p = 0.028, two-tailed, r = 0.898``.
- :func:`aggregate`, :func:`compare_roles`, :func:`compare_conditions`, :func:`compare_params` and
  :func:`paper_comparisons`: the comparisons of the paper from the per-run metrics table, with
  :func:`adjust_holm` within families; :func:`session_comparisons` runs them for any session
  (any conditions and parameter sets), reporting comparisons that cannot run as findings.

The convention and every option are documented in ``docs/stats.md``. pingouin (slow to import) is
imported on first use.
"""

from __future__ import annotations

from msdata.stats._compare import (
    FAMILIES,
    ID_COLUMNS,
    STATS_COLUMNS,
    adjust_holm,
    aggregate,
    compare_conditions,
    compare_params,
    compare_roles,
    msi_column,
)
from msdata.stats._session import HEAD_ROLL_COLUMNS, fitted_parameters, paper_comparisons, session_comparisons
from msdata.stats._signed_rank import ALTERNATIVES, NAN_POLICIES, WILCOXON_COLUMNS, ZERO_METHODS, wilcoxon
from msdata.stats._text import format_result, p_text

__all__ = [
    "ALTERNATIVES",
    "FAMILIES",
    "HEAD_ROLL_COLUMNS",
    "ID_COLUMNS",
    "NAN_POLICIES",
    "STATS_COLUMNS",
    "WILCOXON_COLUMNS",
    "ZERO_METHODS",
    "adjust_holm",
    "aggregate",
    "compare_conditions",
    "compare_params",
    "compare_roles",
    "fitted_parameters",
    "format_result",
    "msi_column",
    "p_text",
    "paper_comparisons",
    "session_comparisons",
    "wilcoxon",
]
