"""Worked example: a participant's MISC ratings → their personal model → the MISC predicted for a new drive.

On the bundled sample session (public API only):

1. analyse the drives (``msdata.pipeline.analyse_drive``): each drive's table of ratings sits beside the
   MISC the published set ``inoue2025_misc`` predicts at each rating;
2. fit participant P02's personal model (``fit_personal_model``: b, K, β₁, β₂ with 95 % intervals) to
   their ratings in every drive but one;
3. predict the held-out drive with it (``predict_misc``: the drive model's input from its first still
   sample, then the rest) and compare with what P02 rated there, and with the published set.

Usage::

    python pipelines/misc_personal_model.py [--participant P02] [--hold-out P02-mild] [--figure out.png]

Prints a short report (and the JSON of the numbers with ``--json``).
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from msdata.pipeline import analyse_drive, fit_personal_model, predict_misc
from msdata.runner import sample_session_path
from msdata.schema import msi_column
from msdata.session import load_session

MISC_SET = "inoue2025_misc"


def _rmse(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean((np.asarray(a) - np.asarray(b)) ** 2)))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--participant", default="P02")
    ap.add_argument("--hold-out", default="P02-mild", help="the 'new' drive, left out of the fit")
    ap.add_argument("--figure", default=None, help="write the held-out drive's figure (PNG) here")
    ap.add_argument("--json", action="store_true", help="print the numbers as JSON")
    args = ap.parse_args(argv)

    session = load_session(sample_session_path())
    results = {d: analyse_drive(session, d) for d in session.drives}
    new = results[args.hold_out]
    known = [r for d, r in results.items() if d != args.hold_out]

    pf = fit_personal_model(known, args.participant)  # free b, K, β₁, β₂; 95 % profile intervals
    fit = pf.result

    rated = new.ratings[
        (new.ratings.participant == args.participant) & new.ratings.phase.isin(["motion", "rest"])
    ]
    role = str(rated["role"].iloc[0])
    exposure = predict_misc(new, role, fit.params)  # the personal model over the new drive, then rest
    personal = exposure.at(rated["t_drive_s"].to_numpy())
    published = rated[msi_column("misc_at_rating", MISC_SET)].to_numpy()
    y = rated["misc_rating"].to_numpy()

    numbers = {
        "participant": args.participant,
        "fitted_on": list(dict.fromkeys(pf.drives)),
        "parameters": {
            k: {"value": float(getattr(fit.params, k)), "ci95": list(fit.ci[k])} for k in fit.free
        },
        "rmse_fit_misc": fit.rmse,
        "loo_rmse_misc": fit.loo_rmse,
        "new_drive": args.hold_out,
        "role": role,
        "n_ratings": int(y.size),
        "rmse_new_drive_personal_misc": _rmse(personal, y),
        "rmse_new_drive_published_misc": _rmse(published, y),
        "predicted_peak_misc": exposure.peak,
        "predicted_peak_time_s": exposure.peak_time_s,
    }
    if args.json:
        print(json.dumps(numbers, indent=2))
    else:
        drives = ", ".join(numbers["fitted_on"])
        print(f"personal model of {args.participant}, fitted to {len(fit.observed)} ratings in {drives}:")
        for k in fit.free:
            lo, hi = fit.ci[k]
            print(f"  {k:8s} = {getattr(fit.params, k):8.3f}   95 % interval [{lo:.3f}, {hi:.3f}]")
        print(f"  RMSE {fit.rmse:.2f}, leave-one-drive-out RMSE {fit.loo_rmse:.2f} (MISC points)")
        print(f"new drive {args.hold_out} ({role}), {y.size} ratings:")
        print(f"  RMSE of the personal model {numbers['rmse_new_drive_personal_misc']:.2f}, "
              f"of {MISC_SET} {numbers['rmse_new_drive_published_misc']:.2f} (MISC points)")  # fmt: skip
        print(
            f"  predicted MISC peak {exposure.peak:.2f}, {exposure.peak_time_s:.0f} s after the drive's start"
        )
    if args.figure:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        t = np.concatenate([exposure.t, exposure.t_rest])
        m = np.concatenate([exposure.output, exposure.output_rest])
        keep = t <= float(rated["t_drive_s"].max()) + 60.0
        fig, ax = plt.subplots(figsize=(6.0, 3.2))
        ax.plot(t[keep], m[keep], "-", label="personal model")
        ax.plot(rated["t_drive_s"], y, "ko", ms=4, label="rated")
        ax.set_xlabel("time since the drive's start [s]")
        ax.set_ylabel("MISC (0–10)")
        ax.set_title(f"{args.participant} on {args.hold_out} (not used in the fit)")
        ax.legend()
        fig.tight_layout()
        fig.savefig(args.figure, dpi=120)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
