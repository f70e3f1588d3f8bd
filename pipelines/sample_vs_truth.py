"""The bundled sample session's results against its truth: prints one JSON document.

Reads the outputs of ``msdata run`` (``--out DIR``, default ``./msdata-out/slalom-sample``) and the
sample's ``truth.json`` (values the generator computed from its own noise-free signals under the
definitions of docs/session.md §5), and reports, per role, how far the numbers a thesis would cite are
from the truth:

- ``head_roll_rms``: |error| of the RMS head roll the statistics use (``head_roll_rms`` of the run:
  about the run mean on the sample, whose head mountings are estimated), deg, over the runs;
- ``corr``: |error| of Pearson r(a_y, head roll) over the runs;
- ``window_edges``: |error| of the run windows' start and end, s (vehicle timeline);
- ``drive_msi``: relative error of the drive MSI peak (``msi_drive_peak_pct__<set>``) per parameter set;
- ``exposure_msi``: relative error of the exposures' slalom and exposure MSI peaks per parameter set and
  condition (``exposures.csv`` against truth.json's ``exposures``);
- ``misc_fits`` (with ``fit_misc``): per participant, which true parameters lie inside the fitted 95 %
  intervals, and the RMSE against the ratings (MISC points).

Usage::

    msdata run --out DIR --no-reports && python pipelines/sample_vs_truth.py DIR

Only the output files, ``truth.json`` and public names of msdata are used.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import pandas as pd

from msdata.runner import sample_session_path
from msdata.schema import CORR_LAT_ACC_HEAD_ROLL, LOO_RMSE_MISC, RMSE_MISC, msi_column, msi_params
from msdata.stats import HEAD_ROLL_COLUMNS


def _stats(err: pd.Series) -> dict[str, float]:
    return {"max": float(err.max()), "median": float(err.median()), "n": int(err.size)}


def _per_role(df: pd.DataFrame, err: pd.Series) -> dict[str, dict[str, float]]:
    return {str(role): _stats(err[df["role"] == role]) for role in sorted(df["role"].unique())}


def _truth_table(truth: dict[str, Any], key: str) -> pd.DataFrame:
    rows = [{**r, "drive": did} for did, d in truth["drives"].items() for r in d[key]]
    return pd.DataFrame(rows)


def run_errors(metrics: pd.DataFrame, truth: dict[str, Any], rms_column: str) -> dict[str, Any]:
    """Per-run errors (head-roll RMS, r, window edges) by role."""
    true = _truth_table(truth, "run_metrics")
    m = metrics.merge(true, on=["drive", "run", "role"], suffixes=("", "_true"))
    edges = pd.concat([(m.start_s - m.start_s_true).abs(), (m.end_s - m.end_s_true).abs()])
    return {
        "runs": len(m),
        "head_roll_rms_column": rms_column,
        "head_roll_rms_deg": _per_role(m, (m[rms_column] - m[f"{rms_column}_true"]).abs()),
        "corr": _per_role(m, (m[CORR_LAT_ACC_HEAD_ROLL] - m[f"{CORR_LAT_ACC_HEAD_ROLL}_true"]).abs()),
        "window_edges_s": _stats(edges),
    }


def drive_errors(drives: pd.DataFrame, truth: dict[str, Any]) -> dict[str, Any]:
    """Relative error of the drive MSI peak per parameter set and role."""
    true = _truth_table(truth, "drive_metrics")
    d = drives.merge(true, on=["drive", "role"], suffixes=("", "_true"))
    out: dict[str, Any] = {}
    for p in msi_params(drives.columns, "drive_peak"):
        col = msi_column("drive_peak", p)
        if f"{col}_true" in d:
            out[p] = _per_role(d, (d[col] / d[f"{col}_true"] - 1.0).abs())
    return out


def exposure_errors(exposures: pd.DataFrame, truth: dict[str, Any]) -> dict[str, Any]:
    """Relative error of the slalom and exposure MSI peaks per parameter set and condition."""
    true = pd.DataFrame([{"exposure": k, **v} for k, v in truth["exposures"].items()])
    e = exposures.merge(true, on="exposure", suffixes=("", "_true"))
    out: dict[str, Any] = {"exposures": len(e)}
    for p in msi_params(exposures.columns, "slalom_peak"):
        for q in ("slalom_peak", "exposure_peak"):
            col = msi_column(q, p)
            err = (e[col] / e[f"{col}_true"] - 1.0).abs()
            out[col] = {str(c): _stats(err[e["condition"] == c]) for c in sorted(e["condition"].unique())}
    return out


def misc_fit_coverage(fits: pd.DataFrame, truth: dict[str, Any]) -> dict[str, Any]:
    """Per participant: the true MISC parameters inside the fitted 95 % intervals, and the RMSE."""
    out: dict[str, Any] = {}
    for row in fits.to_dict("records"):
        true = truth["participants"][row["participant"]]["misc"]["params"]
        inside = {k: bool(row[f"{k}_ci_low"] <= v <= row[f"{k}_ci_high"]) for k, v in true.items()}
        out[f"{row['participant']}/{row['role']}"] = {
            "inside": inside,
            RMSE_MISC: row[RMSE_MISC],
            LOO_RMSE_MISC: row[LOO_RMSE_MISC],
        }
    n_in = sum(all(v["inside"].values()) for v in out.values())
    n_par = sum(sum(v["inside"].values()) for v in out.values())
    n_all = sum(len(v["inside"]) for v in out.values())
    return {"participants_all_inside": n_in, "intervals_inside": f"{n_par}/{n_all}", "per": out}


def _require(*paths: Path) -> None:
    """Exit with a message naming the first missing file (the outputs of ``msdata run --out DIR``)."""
    for p in paths:
        if not p.is_file():
            raise SystemExit(f"{p}: not found; expected the outputs of `msdata run --out DIR` and truth.json")


def main(argv: list[str] | None = None) -> dict[str, Any]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", nargs="?", default="msdata-out/slalom-sample", help="msdata run's --out")
    ap.add_argument("--truth", default=str(sample_session_path() / "truth.json"))
    args = ap.parse_args(argv)
    out = Path(args.out)
    _require(out / "provenance.json", out / "metrics.csv", out / "drives.csv", Path(args.truth))
    truth = json.loads(Path(args.truth).read_text(encoding="utf-8"))
    prov = json.loads((out / "provenance.json").read_text(encoding="utf-8"))
    if prov.get("complete") is not True:
        where = out / "provenance.json"
        raise SystemExit(f"{where}: the output set is incomplete; rerun `msdata run --out {out}`")
    rms_column = HEAD_ROLL_COLUMNS[prov["configuration"]["head_roll_rms"]]
    result: dict[str, Any] = {
        **run_errors(pd.read_csv(out / "metrics.csv"), truth, rms_column),
        "drive_msi_peak_rel_error": drive_errors(pd.read_csv(out / "drives.csv"), truth),
    }
    if (out / "exposures.csv").is_file() and "exposures" in truth:
        result["exposure_msi_peak_rel_error"] = exposure_errors(pd.read_csv(out / "exposures.csv"), truth)
    if (out / "misc_fits.csv").is_file():
        result["misc_fits"] = misc_fit_coverage(pd.read_csv(out / "misc_fits.csv"), truth)
    print(json.dumps(result, indent=2))
    return result


if __name__ == "__main__":
    main()
