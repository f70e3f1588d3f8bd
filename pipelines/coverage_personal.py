"""Coverage study of the personal MISC models: prints one JSON document.

Many synthetic participants, each with their own b, K, β₁, β₂ and rating noise, rate the sample's drives;
each is fitted with ``msdata.svc.fit`` (free b, K, β₁, β₂; 95 % profile-likelihood intervals; no
leave-one-out) and the study reports, per parameter, the coverage of the 95 % intervals (with its own
Wilson 95 % interval), the relative bias of the fitted values and the share of intervals open at a bound.

- **Population**: the sample generator's (``msdata.simulate.sample_misc.draw_misc_participant``):
  b log-uniform 0.4–0.9 m/s², K uniform 30–70, β₁ uniform 40–80 s, β₂ uniform 12–30 s (3 significant
  digits), the other fields as ``inoue2025_misc``; rating noise SD uniform 0.3–0.5 MISC points.
- **Drives**: the head motion of the bundled sample's slalom drives, as the drive pipeline feeds it to the
  model (``drive_exposure`` of the analysed drives, then 1500 s of rest). Participant i rates the drives
  (drive × role) of sample participant i mod 6 (4–5 drives each): real head motion of the generator, only
  the person, the rating times and the noise vary.
- **Rating times**: as the sample's: the first uniformly 5–65 s after the drive's start, then one every
  60 s up to 480 s after its end (during the drive and in the rest after it).
- **Ratings**: true MISC (``predict_exposures`` with the participant's set) + N(0, SD²), then
  ``integer``: rounded to an integer and clipped to 0–10, as people rate; ``continuous`` (the control):
  only clipped to 0–10 (the fit accepts nothing outside), not rounded; both from the same noise draw.

Usage::

    python pipelines/coverage_personal.py [--participants 200] [--seed 2025] [--jobs 2]
        [--variants integer,continuous] [--out per_participant.csv]

The JSON holds the design, the per-variant per-parameter table, the timings and the machine's load.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np

from msdata.simulate.sample_misc import (
    MISC_SET,
    RATING_AFTER_S,
    RATING_EVERY_S,
    RATING_FIRST_S,
    draw_misc_participant,
)
from msdata.svc import fit, get_params, make_exposure_stimuli, predict_exposures

PARAMS = ("b_m_s2", "K", "beta1_s", "beta2_s")
REST_S = 1500.0
VARIANTS = ("integer", "continuous")
Drive = dict[str, Any]


def sample_designs() -> list[list[Drive]]:
    """Per sample participant (P01…P06) their drives × roles as the drive model saw them
    (``msdata.pipeline.drive_exposure``: ``t``, ``omega``, ``f``, ``g0``, ``rest_f``); analyses the
    bundled sample's drives (≈ 1 min)."""
    from msdata.pipeline import analyse_drive, drive_exposure
    from msdata.runner import sample_session_path
    from msdata.session import load_session

    session = load_session(sample_session_path())
    by_person: dict[str, list[Drive]] = {}
    for d in session.drives:
        res = analyse_drive(session, d)
        r = res.ratings
        for role in sorted(res.drive_signals):
            who = sorted(set(r.loc[r["role"] == role, "participant"]))
            for pid in who:
                by_person.setdefault(str(pid), []).append(drive_exposure(res, role))
    return [by_person[p] for p in sorted(by_person)]


def rating_times(rng: np.random.Generator, drive_end_s: float) -> np.ndarray:
    """Rating times on a drive's axis (s from its start) as the sample's: the first 5–65 s after the
    start, then every minute up to :data:`RATING_AFTER_S` after the drive's end."""
    first = float(rng.uniform(*RATING_FIRST_S))
    n = int((drive_end_s + RATING_AFTER_S - first) // RATING_EVERY_S) + 1
    return np.asarray(first + RATING_EVERY_S * np.arange(n))


def make_participant(design: Sequence[Drive], rng: np.random.Generator) -> dict[str, Any]:
    """One synthetic participant on a design: parameters and noise SD (the sample's population), the
    exposures with fresh rating times, the true MISC there and the ratings (``integer``: rounded and
    clipped to 0–10; ``continuous``: clipped only), from one draw of the noise."""
    person = draw_misc_participant(rng)
    times = [rating_times(rng, float(d["t"][-1])) for d in design]
    stim = make_exposure_stimuli(
        [d["t"] for d in design], [d["omega"] for d in design], [d["f"] for d in design],
        g0=[d["g0"] for d in design], rest_f=[d["rest_f"] for d in design],
        obs_times_s=times, rest_s=REST_S,
    )  # fmt: skip
    true = predict_exposures(stim, get_params(MISC_SET, **person["params"]))[0]
    latent = true + rng.normal(0.0, person["rating_noise_sd"], true.size)
    return {
        "params": person["params"],
        "noise_sd": person["rating_noise_sd"],
        "stimuli": stim,
        "true_misc": true,
        "ratings": {
            "integer": np.clip(np.rint(latent), 0.0, 10.0),
            "continuous": np.clip(latent, 0.0, 10.0),
        },
    }


def fit_row(person: dict[str, Any], variant: str, pid: int) -> dict[str, Any]:
    """One participant × variant (``integer`` or ``continuous`` ratings): ``msdata.svc.fit`` with its
    defaults (free b, K, β₁, β₂; 95 % profile intervals) without leave-one-out; the truth, the fitted
    values, intervals and open ends (NaN and ``error`` when the fit raised), and its wall time."""
    row: dict[str, Any] = {"participant": pid, "variant": variant, "noise_sd": person["noise_sd"]}
    row["n_ratings"] = int(person["true_misc"].size)
    y = person["ratings"][variant]
    row["share_zero"] = float(np.mean(y == 0))
    t0 = time.perf_counter()
    try:
        r = fit(person["stimuli"], y, params=MISC_SET, loo=False, n_jobs=1)
    except Exception as exc:  # a failed fit is counted, not fatal
        r, row["error"] = None, f"{type(exc).__name__}: {exc}"
    row["fit_s"] = time.perf_counter() - t0
    row["success"] = bool(r is not None and r.success)
    for k in PARAMS:
        row[f"{k}_true"] = float(person["params"][k])
        row[k], row[f"{k}_ci_low"], row[f"{k}_ci_high"] = math.nan, math.nan, math.nan
        row[f"{k}_open_low"], row[f"{k}_open_high"] = False, False
        if r is not None:
            row[k] = float(getattr(r.params, k))
            row[f"{k}_ci_low"], row[f"{k}_ci_high"] = r.ci[k]
            row[f"{k}_open_low"], row[f"{k}_open_high"] = r.ci_open[k]
    return row


def wilson(k: int, n: int) -> tuple[float, float]:
    """Wilson 95 % interval of a proportion k/n (scipy's ``binomtest``)."""
    from scipy.stats import binomtest

    if n == 0:
        return (math.nan, math.nan)
    ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    return (float(ci.low), float(ci.high))


def summarise(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Per parameter of one variant's rows: coverage of the 95 % intervals (share containing the truth,
    Wilson interval), median and mean relative bias (fitted/true − 1), shares open at the lower / upper
    bound; and the shares of fits that raised or did not converge. Fits that raised count in neither."""
    ok = [r for r in rows if "error" not in r]
    out: dict[str, Any] = {
        "n": len(rows),
        "n_fitted": len(ok),
        "share_failed": (len(rows) - len(ok)) / len(rows) if rows else math.nan,
        "share_not_converged": sum(not r["success"] for r in ok) / len(rows) if rows else math.nan,
        "params": {},
    }
    for k in PARAMS:
        inside = sum(r[f"{k}_ci_low"] <= r[f"{k}_true"] <= r[f"{k}_ci_high"] for r in ok)
        rel = np.array([r[k] / r[f"{k}_true"] - 1.0 for r in ok])
        n = len(ok)
        out["params"][k] = {
            "coverage": inside / n if n else math.nan,
            "coverage_ci95": list(wilson(inside, n)),
            "n_inside": int(inside),
            "median_rel_bias": float(np.median(rel)) if n else math.nan,
            "mean_rel_bias": float(np.mean(rel)) if n else math.nan,
            "share_open_low": sum(r[f"{k}_open_low"] for r in ok) / n if n else math.nan,
            "share_open_high": sum(r[f"{k}_open_high"] for r in ok) / n if n else math.nan,
            "miss_low": sum(r[f"{k}_true"] < r[f"{k}_ci_low"] for r in ok) / n if n else math.nan,
            "miss_high": sum(r[f"{k}_true"] > r[f"{k}_ci_high"] for r in ok) / n if n else math.nan,
        }
    return out


def run_study(
    designs: Sequence[Sequence[Drive]],
    n: int,
    seed: int,
    variants: Sequence[str],
    jobs: int = 1,
    progress: Callable[[int], None] | None = None,
) -> list[dict[str, Any]]:
    """Participants 0…n−1 (participant i on ``designs[i % len(designs)]``, its own random stream from
    ``SeedSequence(seed).spawn``, so the result does not depend on ``jobs``), each fitted per variant;
    one row per participant × variant, in that order."""
    streams = np.random.SeedSequence(seed).spawn(n)

    def one(i: int) -> list[dict[str, Any]]:
        person = make_participant(designs[i % len(designs)], np.random.default_rng(streams[i]))
        rows = [fit_row(person, v, i) for v in variants]
        if progress is not None:
            progress(i)
        return rows

    with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        return [row for rows in pool.map(one, range(n)) for row in rows]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--participants", type=int, default=200, help="synthetic participants (default 200)")
    ap.add_argument("--seed", type=int, default=2025, help="random seed (default 2025)")
    ap.add_argument("--jobs", type=int, default=1, help="participants fitted at a time (threads)")
    ap.add_argument("--variants", default="integer,continuous", help=f"comma-separated, of {VARIANTS}")
    ap.add_argument("--out", default=None, help="also write the per-participant table (CSV) here")
    args = ap.parse_args(argv)
    variants = [v for v in args.variants.split(",") if v]
    if not variants or set(variants) - set(VARIANTS):
        ap.error(f"--variants: names among {', '.join(VARIANTS)}")
    t0 = time.perf_counter()
    designs = sample_designs()
    t_design = time.perf_counter() - t0
    warm = make_participant(designs[0], np.random.default_rng(0))  # JIT cache load / compile
    for v in variants:
        fit_row(warm, v, -1)
    load0, c0, t1 = os.getloadavg(), time.process_time(), time.perf_counter()
    rows = run_study(designs, args.participants, args.seed, variants, args.jobs)
    wall, cpu = time.perf_counter() - t1, time.process_time() - c0
    doc = {
        "study": "coverage_personal",
        "command": "python pipelines/coverage_personal.py " + " ".join(argv if argv is not None else []),
        "machine": {
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
            "load_avg_start": load0,
            "load_avg_end": os.getloadavg(),
        },
        "design": {
            "participants": args.participants,
            "seed": args.seed,
            "jobs": args.jobs,
            "drive_sets": [len(d) for d in designs],
            "rest_s": REST_S,
            "params": MISC_SET,
            "population": "msdata.simulate.sample_misc.draw_misc_participant",
        },
        "time": {"designs_s": t_design, "fits_wall_s": wall, "fits_cpu_s": cpu},
        "fit_s_median": {
            v: float(np.median([r["fit_s"] for r in rows if r["variant"] == v])) for v in variants
        },
        "variants": {v: summarise([r for r in rows if r["variant"] == v]) for v in variants},
    }
    print(json.dumps(doc, indent=2))
    if args.out:
        import pandas as pd

        from msdata.fileio import atomic_write_text

        atomic_write_text(args.out, pd.DataFrame(rows).to_csv(index=False))
    return 0


if __name__ == "__main__":
    import sys

    raise SystemExit(main(sys.argv[1:]))
