"""Benchmark of ``msdata run`` as a user runs it (a fresh process each time), printing JSON.

Targets (issue 13, on this 2-core machine):

- the bundled sample session with reports in <= 8 s wall with ``--jobs 2``;
- with reports at most 1.6x the same run with ``--no-reports`` (``reports_ratio_jobs1`` and
  ``reports_ratio_jobs2``: the reports cost at most 60 % more);

and of issue 7: without reports, a session 10x longer takes <= 10x as long (``--scale``, default 10: the
sample's drives replicated with new participant and drive ids, reading the same files; ``--skip-scale``
leaves it out); and of issue 23: ``msdata --version`` (the console script beside this interpreter, a
fresh process each time, median of 21; target <= 0.1 s) and a rerun with nothing changed (the same
output folder, without ``--force``; target <= 2 s). ``--quick`` measures only these two.

Every timed run uses ``--force`` and a fresh output folder, so nothing is reused from a cache. The four
runs (jobs 1 and 2, with and without reports) take turns, ``--repeat`` rounds of them; the medians are
reported, the reports' cost as the median of each round's ratio (with / without reports, run one after
the other), with the load average before and after (the machine may be shared).

    python pipelines/bench_run.py [--repeat 5] [--scale 10] [--skip-scale] [--quick]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
from functools import partial
from pathlib import Path
from statistics import median

from msdata.runner import sample_session_path


def replicate_session(src: Path, dst: Path, copies: int) -> Path:
    """A session ``copies`` times the sample: every participant and drive id gets a suffix
    ``_k``; the data files are those of the sample (absolute paths), so only the work grows."""
    text = (src / "session.toml").read_text(encoding="utf-8")
    head, _, rest = text.partition("[[participants]]")
    people_and_drives = "[[participants]]" + rest
    pre_drives, _, drives = people_and_drives.partition("[[drives]]")
    drives = "[[drives]]" + drives
    ids = [p["id"] for p in tomllib.loads(text)["participants"]]
    drive_ids = [d["id"] for d in tomllib.loads(text)["drives"]]
    out = [head]
    dst.mkdir(parents=True, exist_ok=True)

    def ratings_copy(m: re.Match[str], k: int) -> str:
        """A copy of a drive's ratings table with the copy's participant ids, in ``dst``."""
        table = (src / m.group(1)).read_text(encoding="utf-8")
        for pid in ids:
            table = re.sub(rf"^{re.escape(pid)},", f"{pid}_{k},", table, flags=re.M)
        path = dst / f"copy{k}" / m.group(1)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(table, encoding="utf-8")
        return f'ratings = "{path.as_posix()}"'

    for k in range(copies):
        block = pre_drives + drives
        for pid in ids:
            block = re.sub(rf'"{re.escape(pid)}"', f'"{pid}_{k}"', block)
        for did in drive_ids:
            block = re.sub(rf'^id = "{re.escape(did)}"', f'id = "{did}_{k}"', block, flags=re.M)
        block = re.sub(r'file = "([^"]+)"', lambda m: f'file = "{(src / m.group(1)).as_posix()}"', block)
        block = re.sub(r'^ratings = "([^"]+)"', partial(ratings_copy, k=k), block, flags=re.M)
        out.append(block)
    (dst / "session.toml").write_text("\n".join(out), encoding="utf-8")
    return dst


def user_env() -> dict[str, str]:
    """The environment of a user's shell: ``CI=true`` (no progress bar), and Python allowed to keep the
    bytecode it compiles (``PYTHONDONTWRITEBYTECODE`` unset: an installed package has its ``.pyc``)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    return {**env, "CI": "true"}


def version_times(n: int = 21) -> list[float]:
    """Wall times of ``msdata --version`` as a user types it (the console script of this environment)."""
    script = Path(sys.executable).with_name("msdata")
    cmd = [str(script)] if script.exists() else [sys.executable, "-m", "msdata"]
    out = []
    for _ in range(n):
        t0 = time.perf_counter()
        subprocess.run([*cmd, "--version"], capture_output=True, check=True, env=user_env())
        out.append(time.perf_counter() - t0)
    return out


def quick(sample: Path, tmp: Path, repeat: int) -> dict[str, object]:
    """``--version`` and a rerun with nothing changed (after one full run into the same folder)."""
    v = version_times()
    timed_run(sample, tmp / "rerun")
    rerun = [timed_run(sample, tmp / "rerun", fresh=False) for _ in range(repeat)]
    return {
        "version_s": round(median(v), 3),
        "version_spread_s": [round(min(v), 3), round(max(v), 3)],
        "meets_version_0_1s": median(v) <= 0.1,
        "rerun_unchanged_s": round(median(rerun), 2),
        "rerun_unchanged_spread_s": [round(min(rerun), 2), round(max(rerun), 2)],
        "meets_rerun_2s": median(rerun) <= 2.0,
    }


def timed_run(session: Path, out: Path, *extra: str, fresh: bool = True) -> float:
    """Wall time of one ``msdata run`` (``fresh``: into a new folder with ``--force``)."""
    if fresh and out.exists():
        shutil.rmtree(out)
    force = ["--force"] if fresh else []
    cmd = [sys.executable, "-m", "msdata", "run", str(session), "--out", str(out), *force, "-q", *extra]
    t0 = time.perf_counter()
    res = subprocess.run(cmd, capture_output=True, text=True, check=False, env=user_env())
    dt = time.perf_counter() - t0
    if res.returncode not in (0, 1):
        raise SystemExit(f"{' '.join(cmd)} failed ({res.returncode}):\n{res.stderr}")
    return dt


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scale", type=int, default=10)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--skip-scale", action="store_true")
    ap.add_argument("--quick", action="store_true", help="only --version and the unchanged rerun")
    args = ap.parse_args(argv)
    sample = sample_session_path()
    tmp = Path(tempfile.mkdtemp(prefix="msdata-bench-run-"))
    res: dict[str, object] = {"cpu_count": os.cpu_count(), "load_avg_before": round(os.getloadavg()[0], 2)}
    if args.quick:
        try:
            res |= quick(sample, tmp, args.repeat)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        res["load_avg_after"] = round(os.getloadavg()[0], 2)
        print(json.dumps(res, indent=2))
        return 0
    kinds = {
        "jobs1_reports": ("--jobs", "1"),
        "jobs1_no_reports": ("--jobs", "1", "--no-reports"),
        "jobs2_reports": ("--jobs", "2"),
        "jobs2_no_reports": ("--jobs", "2", "--no-reports"),
    }
    try:
        # warm the numba cache once (a user's first run compiles; the benchmark measures steady use)
        timed_run(sample, tmp / "warm", "--no-reports")
        times: dict[str, list[float]] = {k: [] for k in kinds}
        for _ in range(args.repeat):  # in turns, so that a change of load hits every kind alike
            for kind, extra in kinds.items():
                times[kind].append(timed_run(sample, tmp / kind, *extra))
        med = {k: median(v) for k, v in times.items()}
        for k, v in med.items():
            res[f"sample_{k}_s"] = round(v, 2)
            res[f"sample_{k}_spread_s"] = [round(min(times[k]), 2), round(max(times[k]), 2)]
        # the ratio of each round's pair (with / without reports, run one after the other), then the
        # median: a change of load during the benchmark moves both runs of a pair alike
        ratios = [
            median(
                a / b for a, b in zip(times[f"jobs{j}_reports"], times[f"jobs{j}_no_reports"], strict=True)
            )
            for j in (1, 2)
        ]
        res["reports_ratio_jobs1"], res["reports_ratio_jobs2"] = (round(r, 2) for r in ratios)
        res["jobs2_speedup"] = round(med["jobs1_reports"] / med["jobs2_reports"], 2)
        res["meets_8s_jobs2"] = med["jobs2_reports"] <= 8.0
        res["meets_ratio_1_6"] = max(ratios) <= 1.6
        res |= quick(sample, tmp, args.repeat)
        if not args.skip_scale:
            big = replicate_session(sample, tmp / "big", args.scale)
            large = [timed_run(big, tmp / "big-out", "--no-reports") for _ in range(max(1, args.repeat // 2))]
            res[f"x{args.scale}_no_reports_s"] = round(median(large), 2)
            res["scale_ratio"] = round(median(large) / med["jobs1_no_reports"], 2)
            res["meets_linear"] = median(large) / med["jobs1_no_reports"] <= args.scale
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    res["load_avg_after"] = round(os.getloadavg()[0], 2)
    print(json.dumps(res, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
