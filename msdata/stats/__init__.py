"""Wilcoxon signed-rank statistics with effect sizes, and the paper's group comparisons.

- :func:`wilcoxon`: one paired test as a one-row tidy DataFrame (z, p, exact p, r, RBC, the share of
  positive differences ...), in the paper's convention (zeros dropped, tie-corrected normal
  approximation, no continuity correction); its options as one typed object: :class:`WilcoxonOptions`.
- :func:`format_result`: the paper's text, ``z = -2.20 (driver < passenger), n = 6, ties = 0, p = 0.028,
  two-tailed, r = 0.898`` (signed z, as in the table), and the fuller ``"report"`` line.
- :func:`aggregate`, :func:`compare_roles`, :func:`compare_conditions`, :func:`compare_params` and
  :func:`paper_comparisons`: the comparisons of the paper from the per-run metrics table and the
  exposures table, with :func:`adjust_holm` within families; :func:`session_comparisons` runs them for
  any session (any conditions and parameter sets), from sound inputs only, reporting comparisons that
  cannot run as findings and the pairs left out in the ``dropped`` column; :func:`cell_means` gives the
  means over the same unit (participant × condition × role), :func:`cell_values` every cell's values and
  soundness at once.

The convention and every option are documented in ``docs/stats.md``. pingouin (slow to import) is
imported on first use.
"""

from __future__ import annotations

from msdata.stats._compare import (
    FAMILIES,
    ID_COLUMNS,
    PAIRINGS,
    STATS_COLUMNS,
    adjust_holm,
    aggregate,
    cell_values,
    check_one_per_cell,
    compare_conditions,
    compare_params,
    compare_roles,
    msi_column,
    resolve_msi,
)
from msdata.stats._session import (
    HEAD_ROLL_COLUMNS,
    TABLE_FAMILIES,
    cell_means,
    condition_order,
    fitted_parameters,
    paper_comparisons,
    session_comparisons,
)
from msdata.stats._signed_rank import (
    ALTERNATIVES,
    NAN_POLICIES,
    WILCOXON_COLUMNS,
    ZERO_METHODS,
    WilcoxonOptions,
    wilcoxon,
)
from msdata.stats._text import format_result, p_text, paper_r

__all__ = [
    "ALTERNATIVES",
    "FAMILIES",
    "HEAD_ROLL_COLUMNS",
    "ID_COLUMNS",
    "NAN_POLICIES",
    "PAIRINGS",
    "STATS_COLUMNS",
    "TABLE_FAMILIES",
    "WILCOXON_COLUMNS",
    "ZERO_METHODS",
    "WilcoxonOptions",
    "adjust_holm",
    "aggregate",
    "cell_means",
    "cell_values",
    "check_one_per_cell",
    "compare_conditions",
    "compare_params",
    "compare_roles",
    "condition_order",
    "fitted_parameters",
    "format_result",
    "msi_column",
    "p_text",
    "paper_comparisons",
    "paper_r",
    "resolve_msi",
    "session_comparisons",
    "warm_up",
    "wilcoxon",
]


def warm_up() -> None:
    """Import what the tests load on first use (SciPy's statistics): the batch runner calls it in a
    thread while the workers analyse the drives, so that the statistics do not wait for it after them."""
    import scipy.stats  # noqa: F401
