"""Benchmark of ``msdata run`` as a user runs it (a fresh process each time), printing JSON.

Targets (issue 7):

- the bundled sample session end to end, reports included, in <= 60 s on this 2-core machine;
- without reports, a session 10x longer takes <= 10x as long (``--scale``, default 10: the sample's
  drives replicated with new participant and drive ids, reading the same files);
- ``--jobs 2`` at least 1.6x faster than ``--jobs 1`` (on the sample session with reports).

Every timed run uses ``--force`` and a fresh output folder, so nothing is reused from a cache.

    python pipelines/bench_run.py [--scale 10] [--repeat 1] [--skip-scale]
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


def timed_run(session: Path, out: Path, *extra: str) -> float:
    if out.exists():
        shutil.rmtree(out)
    cmd = [sys.executable, "-m", "msdata", "run", str(session), "--out", str(out), "--force", "-q", *extra]
    t0 = time.perf_counter()
    res = subprocess.run(cmd, capture_output=True, text=True, check=False, env={**os.environ, "CI": "true"})
    dt = time.perf_counter() - t0
    if res.returncode not in (0, 1):
        raise SystemExit(f"{' '.join(cmd)} failed ({res.returncode}):\n{res.stderr}")
    return dt


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scale", type=int, default=10)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--skip-scale", action="store_true")
    args = ap.parse_args(argv)
    sample = sample_session_path()
    tmp = Path(tempfile.mkdtemp(prefix="msdata-bench-run-"))
    res: dict[str, object] = {"cpu_count": os.cpu_count(), "load_avg": os.getloadavg()[0]}
    try:
        # warm the numba cache once (a user's first run compiles; the benchmark measures steady use)
        timed_run(sample, tmp / "warm", "--no-reports")
        j1 = [timed_run(sample, tmp / "j1", "--jobs", "1") for _ in range(args.repeat)]
        j2 = [timed_run(sample, tmp / "j2", "--jobs", "2") for _ in range(args.repeat)]
        res["sample_with_reports_jobs1_s"] = round(median(j1), 2)
        res["sample_with_reports_jobs2_s"] = round(median(j2), 2)
        res["jobs2_speedup"] = round(median(j1) / median(j2), 2)
        res["meets_60s"] = min(median(j1), median(j2)) <= 60.0
        res["meets_speedup_1_6"] = median(j1) / median(j2) >= 1.6
        if not args.skip_scale:
            base = [timed_run(sample, tmp / "base", "--no-reports") for _ in range(args.repeat)]
            big = replicate_session(sample, tmp / "big", args.scale)
            large = [timed_run(big, tmp / "big-out", "--no-reports") for _ in range(args.repeat)]
            res["sample_no_reports_s"] = round(median(base), 2)
            res[f"x{args.scale}_no_reports_s"] = round(median(large), 2)
            res["scale_ratio"] = round(median(large) / median(base), 2)
            res["meets_linear"] = median(large) / median(base) <= args.scale
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(json.dumps(res, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
