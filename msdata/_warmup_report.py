"""Warm-up imported by the batch runner's fork server when the run writes reports (``multiprocessing``
forkserver preload, after ``msdata._warmup``).

It renders one report page in memory (:func:`msdata.report.warm_up`), once, in the fork server, so that
every worker forked from it starts with matplotlib's PDF and text machinery loaded. Like
``msdata._warmup`` it keeps nothing, ignores any failure (it only saves time) and is never imported by
the library itself.
"""

from __future__ import annotations

from msdata import report


def warm_up() -> None:
    """Render one small report page in memory; any failure is ignored (see ``msdata._warmup``)."""
    try:
        report.warm_up()
    except Exception:  # the warm-up only saves time
        return


warm_up()
