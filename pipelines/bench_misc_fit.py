"""Benchmark of the personal MISC models on the bundled sample session: prints one JSON document.

The sample's drives are analysed first (not timed); then, per participant, ``fit_personal_model`` over
all their drives with the defaults of ``msdata run`` (free b, K, β₁, β₂; 95 % profile intervals;
leave-one-drive-out), timed (wall and CPU, median of ``--repeats``), with the number of parameter sets
evaluated and what the fit found against the sample's truth: the fitted values and intervals, whether
each true value lies inside, the RMSE of the fitted model and of the true model against the ratings.
Target: a personal fit over a participant's drives in ≤ 30 s on the 2-core development machine; the JIT
compile is excluded (a warm-up fit first).

Usage::

    python pipelines/bench_misc_fit.py [--repeats 3] [--participants P01,P02] [--out bench_misc_fit.json]

The numbers depend on the machine and its load; report medians and the load average printed.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from typing import Any

import numpy as np

from msdata.fileio import atomic_write_text
from msdata.pipeline import analyse_drive, fit_personal_model
from msdata.runner import sample_session_path
from msdata.session import load_session

TARGET_S = 30.0


def _timed(fn: Any, repeats: int) -> tuple[Any, dict[str, float]]:
    walls, cpus, out = [], [], None
    for _ in range(repeats):
        c0, t0 = time.process_time(), time.perf_counter()
        out = fn()
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    wall = statistics.median(walls)
    return out, {"median_s": wall, "max_s": max(walls), "median_cpu_s": statistics.median(cpus)}


def _participant(results: list[Any], pid: str, truth: dict[str, Any], repeats: int) -> dict[str, Any]:
    pf, t = _timed(lambda: fit_personal_model(results, pid), repeats)
    r = pf.result
    true = truth["participants"][pid]["misc"]["params"]
    values = {
        k: {
            "true": true[k],
            "fitted": float(getattr(r.params, k)),
            "ci95": [float(x) for x in r.ci[k]],
            "ci_open": list(r.ci_open[k]),
            "inside": bool(r.ci[k][0] <= true[k] <= r.ci[k][1]),
        }
        for k in r.free
    }
    rated = pf.ratings
    true_misc = np.concatenate(
        [
            np.asarray(truth["drives"][d]["misc_ratings"]["true_misc"][role])
            for d, role in rated[["drive", "role"]].drop_duplicates().itertuples(index=False)
        ]
    )
    return {
        "participant": pid,
        "drives": list(dict.fromkeys(pf.drives)),
        "n_ratings": int(r.observed.size),
        "time": t,
        "within_target": t["median_s"] <= TARGET_S,
        "n_evaluations": r.n_evaluations,
        "values": values,
        "all_inside": all(v["inside"] for v in values.values()),
        "rmse_misc": r.rmse,
        "loo_rmse_misc": r.loo_rmse,
        "rmse_true_model_misc": float(np.sqrt(np.mean((rated["misc_rating"].to_numpy() - true_misc) ** 2))),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=3, help="timed fits per participant (median)")
    ap.add_argument("--participants", default="", help="comma-separated ids (default: all)")
    ap.add_argument("--out", default=None, help="also write the JSON here")
    args = ap.parse_args(argv)
    root = sample_session_path()
    session = load_session(root)
    truth = json.loads((root / "truth.json").read_text(encoding="utf-8"))
    t0 = time.perf_counter()
    results = [analyse_drive(session, d) for d in session.drives]
    analyse_s = time.perf_counter() - t0
    people = [p for p in args.participants.split(",") if p] or sorted(truth["participants"])
    fit_personal_model(results, people[0], ci=False, loo=False)  # warm-up: JIT cache load / compile
    rows = [_participant(results, p, truth, args.repeats) for p in people]
    doc = {
        "benchmark": "bench_misc_fit",
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version(), "load_avg": os.getloadavg()},
        "session": str(root),
        "analyse_drives_s": analyse_s,
        "repeats": args.repeats,
        "target_s": TARGET_S,
        "participants": rows,
        "summary": {
            "all_within_target": all(r["within_target"] for r in rows),
            "max_fit_s": max(r["time"]["median_s"] for r in rows),
            "total_fit_s": sum(r["time"]["median_s"] for r in rows),
            "total_fit_cpu_s": sum(r["time"]["median_cpu_s"] for r in rows),
            "participants_all_inside": sum(r["all_inside"] for r in rows),
            "intervals_inside": sum(v["inside"] for r in rows for v in r["values"].values()),
            "intervals": sum(len(r["values"]) for r in rows),
        },
    }
    text = json.dumps(doc, indent=2)
    print(text)
    if args.out:
        atomic_write_text(args.out, text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
