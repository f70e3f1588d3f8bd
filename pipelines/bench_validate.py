"""Benchmark of the model-against-human-data comparison: prints one JSON document.

Measures (JIT cache load excluded by a warm-up on a short stimulus):

- ``grid``: the 25-condition 2-h grid of McCauley et al. (1976) for one parameter set as one batch,
  (25, 720 001, 3) at dt = 0.01 s (18 M model steps), with ``simulate(..., n_jobs=-1, keep="msi")``
  (target ≤ 3 s on a 2-core machine), and the same through ``validate`` (which also builds the
  stimuli and reads MSI only at the observation times);
- ``fit``: a fit of b on that grid, alone (``ci=False, loo=False``) and with the 95 % profile
  intervals and the leave-one-condition-out RMSE (target ≤ 60 s), with the fitted values.

Usage::

    python pipelines/bench_validate.py [--part grid|fit|all] [--repeats 3] [--params inoue2023]
                                       [--out bench_validate.json]

The numbers depend on the machine and on its load; report medians and the load average printed.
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
from msdata.svc import fit, simulate
from msdata.svc.validation import published_stimuli, validate

DT = 0.01
DURATION_S = 7200.0


def _median_time(fn: Any, repeats: int) -> dict[str, float]:
    """Median wall and CPU time of ``repeats`` calls, s, and the cores used (CPU / wall)."""
    walls, cpus = [], []
    for _ in range(repeats):
        c0, t0 = time.process_time(), time.perf_counter()
        fn()
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    wall, cpu = statistics.median(walls), statistics.median(cpus)
    return {
        "median_s": wall,
        "min_s": min(walls),
        "max_s": max(walls),
        "median_cpu_s": cpu,
        "cores_used": cpu / wall,
    }


def bench_grid(params: str, repeats: int) -> dict[str, Any]:
    """The 2-h grid: one (25, n, 3) batch through simulate, and validate() on that dataset."""
    stim, obs = published_stimuli("mccauley1976_2h", dt_s=DT, duration_s=DURATION_S)
    t, f = stim.t, stim.f
    omega = np.zeros_like(f)
    simulate(t[:100], omega[:2, :100], f[:2, :100], params=params, n_jobs=-1, keep="msi")  # warm-up
    msi: dict[str, Any] = {}

    def run() -> None:
        msi["end"] = simulate(t, omega, f, params=params, n_jobs=-1, keep="msi").msi_end

    out: dict[str, Any] = {"n_conditions": int(f.shape[0]), "n_samples": int(t.size), "dt_s": DT}
    out["model_steps"] = int(f.shape[0] * (t.size - 1))
    out["simulate_batch"] = _median_time(run, repeats)
    out["simulate_batch"]["steps_per_s"] = out["model_steps"] / out["simulate_batch"]["median_s"]
    pred = np.asarray(msi["end"])
    e = pred - obs["observed_pct"].to_numpy()
    out["rmse_pct"] = float(np.sqrt(np.mean(e**2)))
    validate(params, "mccauley1976_2h", dt_s=0.5)  # warm-up of the sampled kernel
    res: dict[str, Any] = {}

    def run_validate() -> None:
        res["v"] = validate(params, "mccauley1976_2h", dt_s=DT, n_jobs=-1)

    out["validate"] = _median_time(run_validate, repeats)
    out["validate_rmse_pct"] = float(res["v"].summary["rmse_pct"].iloc[0])
    out["target_s"] = 3.0
    return out


def bench_fit(params: str, repeats: int) -> dict[str, Any]:
    """A fit of b on the 2-h grid: alone, and with intervals and leave-one-condition-out."""
    stim, obs = published_stimuli("mccauley1976_2h", dt_s=DT, duration_s=DURATION_S)
    y = obs["observed_pct"].to_numpy()
    small, small_obs = published_stimuli("mccauley1976_2h", dt_s=1.0)
    fit(small, small_obs["observed_pct"], params, ["b"], loo=False)  # warm-up of the kernels
    got: dict[str, Any] = {}

    def plain() -> None:
        got["plain"] = fit(stim, y, params, ["b"], ci=False, loo=False)

    def full() -> None:
        got["full"] = fit(stim, y, params, ["b"])

    out: dict[str, Any] = {"free": ["b_m_s2"], "start": params, "dataset": "mccauley1976_2h"}
    out["fit_only"] = _median_time(plain, repeats)
    out["fit_only"]["n_evaluations"] = got["plain"].n_evaluations
    out["fit_ci_loo"] = _median_time(full, max(1, repeats // 3))
    r = got["full"]
    out["fit_ci_loo"]["n_evaluations"] = r.n_evaluations
    out["b_m_s2"] = r.params.b_m_s2
    out["ci95"] = list(r.ci["b_m_s2"])
    out["rmse_pct"] = r.rmse_pct
    out["loo_rmse_pct"] = r.loo_rmse_pct
    out["target_s"] = 60.0
    return out


def main(argv: list[str] | None = None) -> dict[str, Any]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    ap.add_argument("--part", choices=("grid", "fit", "all"), default="all")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--params", default="inoue2023")
    ap.add_argument("--out", default=None, help="also write the JSON here (atomically)")
    args = ap.parse_args(argv)

    import numba

    report: dict[str, Any] = {
        "benchmark": "msdata.svc.validation / msdata.svc.fit",
        "params": args.params,
        "machine": {
            "python": platform.python_version(),
            "numpy": np.__version__,
            "numba": numba.__version__,
            "cpu_count": os.cpu_count(),
            "numba_threads": numba.get_num_threads(),
            "loadavg_1min_at_start": os.getloadavg()[0],
            "note": "shared machine: timings are medians and may be inflated by other users",
        },
    }
    if args.part in ("grid", "all"):
        report["grid"] = bench_grid(args.params, args.repeats)
    if args.part in ("fit", "all"):
        report["fit"] = bench_fit(args.params, args.repeats)
    report["machine"]["loadavg_1min_at_end"] = os.getloadavg()[0]
    text = json.dumps(report, indent=2)
    print(text)
    if args.out:
        atomic_write_text(args.out, text + "\n")
    return report


if __name__ == "__main__":
    main()
