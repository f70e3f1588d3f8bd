"""Analyse a session folder with msdata's public API: the example to copy for your own studies.

It does what ``msdata run`` does, in a few readable steps: load and validate the manifest, analyse each
drive (import, clock alignment, run segmentation, head frames, metrics and the SVC MSI), compare
drivers and passengers with Wilcoxon signed-rank tests in the paper's convention, and draw the paper's
Fig. 11 (correlation of vehicle lateral acceleration and head roll, by role).

    python pipelines/analyse_session.py [SESSION] [--out DIR]

SESSION defaults to the bundled sample session. Writes ``metrics.csv`` (per run × role), ``drives.csv``
(per drive × role: the drive MSI), ``stats.csv`` and ``fig11_correlation.png`` in DIR (default
``./msdata-out/analyse_session``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import pandas as pd

from msdata.fileio import atomic_path
from msdata.pipeline import analyse_drive, analyse_exposures, resolve_options
from msdata.report import plot_role_comparison
from msdata.runner import sample_session_path
from msdata.schema import msi_column
from msdata.session import load_session
from msdata.stats import session_comparisons


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("session", nargs="?", type=Path, default=None, help="session folder or session.toml")
    ap.add_argument("--out", type=Path, default=Path("msdata-out") / "analyse_session")
    args = ap.parse_args(argv)

    # 1. the manifest: every problem is reported at once, before any file is read
    session = load_session(args.session or sample_session_path())
    # the analysis options: the manifest's [analysis], resolved once (overrides as keywords, e.g.
    # resolve_options(session, rate_hz=50.0); an unknown name raises, with a "did you mean")
    options = resolve_options(session)

    # 2. one drive at a time: load -> clocks -> mountings -> runs -> frames -> run metrics -> drive model
    results = [analyse_drive(session, drive_id, options) for drive_id in session.drives]
    metrics = pd.concat([r.metrics for r in results], ignore_index=True)  # one row per run x role
    drives = pd.concat([r.drives for r in results], ignore_index=True)  # one row per drive x role
    # one exposure per participant x condition x role: their recordings chained in time
    exposures = analyse_exposures(session, {r.drive: r for r in results}, options).table
    for r in results:
        for f in r.findings:
            if f.severity in ("critical", "error"):
                print(f)

    # 3. per condition and role: means over participants (head roll about the run mean; the slalom MSI:
    #    the model over the exposure's slalom runs only, then 25 min of rest)
    cols = ["rms_head_roll_demeaned_deg", "corr_lat_acc_head_roll"]
    per_person = metrics.groupby(["condition", "role", "participant"])[cols].mean()
    print(per_person.groupby(["condition", "role"]).mean().round(4).to_string())
    msi = [msi_column(q, p) for p in session.analysis.params for q in ("slalom_peak", "exposure_peak")]
    print(exposures.groupby(["condition", "role"])[msi].mean().round(4).to_string())

    # 4. Wilcoxon signed-rank tests, the paper's convention (z, n, ties, p two-tailed, r), on the
    #    manifest's choices of MSI quantity and head-roll RMS
    stats, notes = session_comparisons(
        metrics,
        exposures,
        msi_quantity=session.analysis.msi_quantity,  # type: ignore[arg-type]
        head_roll_rms=session.head_roll_rms,
        holm=True,
    )
    for row in stats.itertuples():
        print(f"{row.family:<22} {row.metric:<30} {row.condition:<13} {row.text}")
    for note in notes:  # comparisons that could not run, participants dropped from a pairing
        print(note)

    # 5. a figure (paper Fig. 11) and the tables, written atomically
    args.out.mkdir(parents=True, exist_ok=True)
    fig = plot_role_comparison(
        metrics, "corr_lat_acc_head_roll", title="Correlation of vehicle a_y and head roll, by role"
    )
    with atomic_path(args.out / "fig11_correlation.png") as tmp:
        fig.savefig(tmp, dpi=120)
    with atomic_path(args.out / "metrics.csv") as tmp:
        metrics.to_csv(tmp, index=False)
    with atomic_path(args.out / "drives.csv") as tmp:
        drives.to_csv(tmp, index=False)
    with atomic_path(args.out / "exposures.csv") as tmp:
        exposures.to_csv(tmp, index=False)
    with atomic_path(args.out / "stats.csv") as tmp:
        stats.to_csv(tmp, index=False)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
