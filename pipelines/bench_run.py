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

Paired mode (``--against REV``): the code of this tree ("new") against another version ("old"): REV is
a git revision of the repository holding this script, checked out in a temporary ``git worktree add
--detach`` (removed at the end, also on an error, Ctrl-C or SIGTERM), or the path of another source tree.
Both run the bundled sample of this tree, in turns, each run a fresh ``python -m msdata run`` process with
``--force`` into a fresh folder, with this interpreter and its installed packages (only ``PYTHONPATH=<tree>``
and the working folder, the tree, differ), after one untimed warm-up run each (numba's cache is per
tree). Round k runs new then old for even k, old then new for odd k (ABBA: a drift of the machine's
speed cancels); with and without reports (``--reports``/``--no-reports`` pick one) at ``--jobs``
(default 2). Reported per configuration: each pair's seconds (new, old), their ratios new/old and the
median ratio, the median of each; both revisions (``git rev-parse``), the machine, the load average
before and after. A tree whose code cannot be imported or run stops the benchmark (exit 1) with the
tree and the end of its stderr.

    python pipelines/bench_run.py [--repeat 5] [--scale 10] [--skip-scale] [--quick]
    python pipelines/bench_run.py --against REV [--repeat 5] [--jobs 2] [--reports | --no-reports]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import tomllib
from collections.abc import Iterator
from contextlib import contextmanager
from functools import partial
from pathlib import Path
from statistics import median

from msdata.runner import sample_session_path

REPO = Path(__file__).resolve().parents[1]
"""The source tree (and git repository) holding this script: the "new" code of the paired mode."""
TAIL_LINES = 30
"""How much of a failed run's stderr is shown."""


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
        for did in drive_ids:  # the drive's own id and the chained drives' after = that id
            block = re.sub(rf'^(id|after) = "{re.escape(did)}"', rf'\1 = "{did}_{k}"', block, flags=re.M)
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


def tree_env(tree: Path | None) -> dict[str, str]:
    """:func:`user_env`, importing msdata from ``tree`` when given (``PYTHONPATH=tree``)."""
    env = user_env()
    return env if tree is None else {**env, "PYTHONPATH": str(tree)}


def stderr_tail(text: str, lines: int = TAIL_LINES) -> str:
    """The last ``lines`` lines of a process's stderr."""
    return "\n".join(text.rstrip().splitlines()[-lines:])


def timed_run(session: Path, out: Path, *extra: str, fresh: bool = True, tree: Path | None = None) -> float:
    """Wall time of one ``msdata run`` (``fresh``: into a new folder with ``--force``); ``tree``: with the
    code of that source tree (``PYTHONPATH`` and working folder). A crash (an exit code other than 0
    and 1, or a traceback) stops the benchmark, naming the tree and the end of its stderr."""
    if fresh and out.exists():
        shutil.rmtree(out)
    force = ["--force"] if fresh else []
    cmd = [sys.executable, "-m", "msdata", "run", str(session), "--out", str(out), *force, "-q", *extra]
    t0 = time.perf_counter()
    res = subprocess.run(cmd, capture_output=True, text=True, check=False, env=tree_env(tree), cwd=tree)
    dt = time.perf_counter() - t0
    if res.returncode not in (0, 1) or "Traceback (most recent call last)" in res.stderr:
        where = "" if tree is None else f" with the code of {tree}"
        raise SystemExit(
            f"bench_run: {' '.join(cmd)}{where} failed (exit {res.returncode}); its stderr ends:\n"
            f"{stderr_tail(res.stderr)}"
        )
    return dt


def pair_orders(repeat: int) -> list[tuple[str, str]]:
    """The order of each round's pair: new first in even rounds, old first in odd ones (ABBA)."""
    return [("new", "old") if k % 2 == 0 else ("old", "new") for k in range(repeat)]


def pair_summary(pairs: list[tuple[float, float]]) -> dict[str, object]:
    """Seconds of each pair (new, old), the ratios new/old, their median, and the median of each."""
    ratios = [new / old for new, old in pairs]
    return {
        "pairs_new_old_s": [[round(new, 2), round(old, 2)] for new, old in pairs],
        "ratios_new_old": [round(r, 3) for r in ratios],
        "ratio_new_old": round(median(ratios), 3),
        "new_s": round(median(new for new, _ in pairs), 2),
        "old_s": round(median(old for _, old in pairs), 2),
    }


def git(repo: Path, *args: str) -> subprocess.CompletedProcess[str]:
    """``git -C repo args`` (captured, not checked)."""
    return subprocess.run(["git", "-C", str(repo), *args], capture_output=True, text=True, check=False)


@contextmanager
def source_tree(against: str, repo: Path, tmp: Path) -> Iterator[Path]:
    """The source tree of ``against``: a folder as it is, or git revision of ``repo`` checked out in a
    detached worktree under ``tmp``, removed on leaving (whatever the reason)."""
    if Path(against).exists():
        if not (Path(against) / "msdata").is_dir():
            raise SystemExit(f"bench_run: {against} is not a source tree of msdata (no msdata/ in it)")
        yield Path(against).resolve()
        return
    dst = tmp / "old"
    try:  # an interruption during the checkout leaves nothing behind either
        res = git(repo, "worktree", "add", "--detach", str(dst), against)
        if res.returncode != 0:
            raise SystemExit(f"bench_run: cannot check out {against!r} of {repo}:\n{stderr_tail(res.stderr)}")
        yield dst
    finally:
        git(repo, "worktree", "remove", "--force", str(dst))
        shutil.rmtree(dst, ignore_errors=True)
        git(repo, "worktree", "prune")


def revision(tree: Path) -> dict[str, object]:
    """The tree, its commit (``git rev-parse HEAD``, None outside git) and whether tracked files differ."""
    res = git(tree, "rev-parse", "--show-toplevel", "HEAD")
    lines = res.stdout.split()
    if res.returncode != 0 or len(lines) != 2 or Path(lines[0]).resolve() != tree.resolve():
        return {"tree": str(tree), "rev": None}
    dirty = git(tree, "status", "--porcelain", "--untracked-files=no").stdout.strip() != ""
    return {"tree": str(tree), "rev": lines[1], "uncommitted_changes": dirty}


def check_tree(tree: Path, label: str) -> None:
    """Stop (exit 1) unless this interpreter imports msdata and its command line from ``tree``."""
    code = "import msdata, msdata.cli; print(msdata.__file__)"
    res = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=False,
        env=tree_env(tree),
        cwd=tree,
    )
    if res.returncode != 0:
        raise SystemExit(
            f"bench_run: the {label} code ({tree}) cannot be imported by {sys.executable}; its stderr ends:\n"
            f"{stderr_tail(res.stderr)}"
        )
    got = Path(res.stdout.strip()).resolve()
    if not got.is_relative_to(tree.resolve()):
        raise SystemExit(f"bench_run: with PYTHONPATH={tree}, msdata was imported from {got}, not that tree")


def paired_configs(args: argparse.Namespace) -> dict[str, tuple[str, ...]]:
    """The configurations of the paired mode: with and without reports, or the one asked for."""
    jobs = ("--jobs", str(args.jobs))
    both = args.reports == args.no_reports  # neither or both flags: both configurations
    configs = {"reports": jobs, "no_reports": (*jobs, "--no-reports")}
    return {k: v for k, v in configs.items() if both or (k == "reports") == args.reports}


def paired_rounds(
    session: Path, tmp: Path, trees: dict[str, Path], configs: dict[str, tuple[str, ...]], repeat: int
) -> dict[str, list[tuple[float, float]]]:
    """Seconds (new, old) of each round's pair, per configuration; one untimed warm-up run per tree."""
    warm = next(iter(configs.values()))  # the reports' configuration when it is asked for (the most code)
    for who, tree in trees.items():
        timed_run(session, tmp / f"warm-{who}", *warm, tree=tree)
    pairs: dict[str, list[tuple[float, float]]] = {k: [] for k in configs}
    for order in pair_orders(repeat):
        for kind, extra in configs.items():
            t = {who: timed_run(session, tmp / f"{kind}-{who}", *extra, tree=trees[who]) for who in order}
            pairs[kind].append((t["new"], t["old"]))
    return pairs


def paired(args: argparse.Namespace, repo: Path = REPO) -> dict[str, object]:
    """The paired mode (``--against``): the code of ``repo`` against ``args.against``, in ABBA rounds."""
    sample = sample_session_path()
    tmp = Path(tempfile.mkdtemp(prefix="msdata-bench-paired-"))
    res: dict[str, object] = {"mode": "paired", "against": args.against}
    try:
        with source_tree(args.against, repo, tmp) as old:
            trees = {"new": repo, "old": old}
            check_tree(repo, "new")
            check_tree(old, f"old ({args.against})")
            res |= {"new": revision(repo), "old": revision(old)}
            res |= {
                "interpreter": sys.executable,
                "python": platform.python_version(),
                "packages": "the same for both: this interpreter's; only PYTHONPATH=<tree> (and cwd) differ",
                "session": str(sample),
                "jobs": args.jobs,
                "repeat": args.repeat,
                "order": [list(o) for o in pair_orders(args.repeat)],
                "cpu_count": os.cpu_count(),
                "platform": platform.platform(),
                "machine": platform.machine(),
                "load_avg_before": round(os.getloadavg()[0], 2),
            }
            pairs = paired_rounds(sample, tmp, trees, paired_configs(args), args.repeat)
            res |= {kind: pair_summary(p) for kind, p in pairs.items()}
            res["load_avg_after"] = round(os.getloadavg()[0], 2)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return res


def full(sample: Path, tmp: Path, args: argparse.Namespace) -> dict[str, object]:
    """The four kinds of run in turns, the ``--quick`` figures and the ``--scale`` session."""
    res: dict[str, object] = {}
    kinds = {
        "jobs1_reports": ("--jobs", "1"),
        "jobs1_no_reports": ("--jobs", "1", "--no-reports"),
        "jobs2_reports": ("--jobs", "2"),
        "jobs2_no_reports": ("--jobs", "2", "--no-reports"),
    }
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
        median(a / b for a, b in zip(times[f"jobs{j}_reports"], times[f"jobs{j}_no_reports"], strict=True))
        for j in (1, 2)
    ]
    res["reports_ratio_jobs1"], res["reports_ratio_jobs2"] = (round(r, 2) for r in ratios)
    res["jobs2_speedup"] = round(med["jobs1_reports"] / med["jobs2_reports"], 2)
    res["meets_8s_jobs2"] = med["jobs2_reports"] <= 8.0
    res["meets_ratio_1_6"] = max(ratios) <= 1.6
    res |= quick(sample, tmp, args.repeat)
    if not args.skip_scale:
        big = replicate_session(sample, tmp / "big", args.scale)
        # with --jobs 2, against the sample's run with --jobs 2 (before: the machine's default jobs
        # against --jobs 1, which mixed the parallel speed-up into the ratio)
        large = [
            timed_run(big, tmp / "big-out", "--no-reports", "--jobs", "2")
            for _ in range(max(1, args.repeat // 2))
        ]
        res[f"x{args.scale}_no_reports_jobs2_s"] = round(median(large), 2)
        res["scale_ratio_jobs2"] = round(median(large) / med["jobs2_no_reports"], 2)
        res["meets_linear"] = median(large) / med["jobs2_no_reports"] <= args.scale
    return res


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    """The command line (see the module's docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scale", type=int, default=10)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--skip-scale", action="store_true")
    ap.add_argument("--quick", action="store_true", help="only --version and the unchanged rerun")
    ap.add_argument("--against", metavar="REV", help="paired mode: this tree against a git revision or tree")
    ap.add_argument("--jobs", type=int, default=2, help="--jobs of the paired mode's runs (default 2)")
    ap.add_argument("--reports", action="store_true", help="paired mode: only the runs with reports")
    ap.add_argument("--no-reports", action="store_true", help="paired mode: only the runs without reports")
    args = ap.parse_args(argv)
    if args.against is None and (args.reports or args.no_reports or args.jobs != 2):
        ap.error("--jobs, --reports and --no-reports belong to the paired mode (--against REV)")
    if args.against is not None and (args.quick or args.skip_scale):
        ap.error("--quick and --skip-scale are not for the paired mode (--against REV)")
    return args


def on_sigterm(signum: int, _frame: object) -> None:
    """SIGTERM unwinds like Ctrl-C, so that temporary folders and worktrees are removed."""
    raise KeyboardInterrupt(signum)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    if args.against is not None:
        signal.signal(signal.SIGTERM, on_sigterm)
        try:
            print(json.dumps(paired(args), indent=2))
        except KeyboardInterrupt:
            print("bench_run: interrupted (the temporary worktree is removed)", file=sys.stderr)
            return 130
        return 0
    sample = sample_session_path()
    tmp = Path(tempfile.mkdtemp(prefix="msdata-bench-run-"))
    res: dict[str, object] = {"cpu_count": os.cpu_count(), "load_avg_before": round(os.getloadavg()[0], 2)}
    try:
        res |= quick(sample, tmp, args.repeat) if args.quick else full(sample, tmp, args)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    res["load_avg_after"] = round(os.getloadavg()[0], 2)
    print(json.dumps(res, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
