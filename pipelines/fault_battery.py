"""The fault battery: bad inputs and faults tried on ``msdata run`` / ``msdata report`` as a user would,
each checked for its exit code, the key words of its message, and that the inputs and the earlier
outputs are unchanged. Prints JSON totals:

    python pipelines/fault_battery.py [--keep DIR] [--only NAME ...]

``cases`` (how many were tried), ``passed``, ``clear_errors`` (refused with an exit code ≠ 0 and a message
holding the key words), ``handled`` (analysed, the fault repaired or masked and reported by a finding),
``tracebacks`` (a Python traceback reached the user), ``silent_results`` (exit 0 without the finding the
fault calls for, or with numbers that disagree with a clean run), and per case what went wrong.
``tests/test_faults.py`` runs the same cases one by one.

The session is a tiny simulated one (one 20-s drive of :func:`msdata.simulate.make_sample_session`),
analysed once for the "earlier outputs" every case starts from.
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import traceback
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

DRIVE = "P01-mild"
RAW = Path("raw") / DRIVE
MTIG = RAW / "mtig.txt"
IC3 = RAW / "ic3_driver.csv"
WAA = RAW / "waa_driver.csv"
SIDECAR = RAW / "waa_driver.csv.columns.toml"


# ====================================================================== the base session
@dataclass(frozen=True)
class Base:
    """The tiny session and the outputs of a clean run of it (the "earlier outputs")."""

    session: Path
    out: Path


def make_base(root: Path) -> Base:
    """Generate the tiny session in ``root/session`` (one drive) and analyse it into ``root/baseline``."""
    from msdata.simulate import SampleDesign, make_sample_session

    design = SampleDesign(
        n_participants=2,
        runs_per_condition=1,
        n_pylons=3,
        conditions=(("mild", 30 / 3.6, 20.0),),
        rosbag_run=(0, "none", 0),
        mcap_run=(0, "none", 0),
        session_name="faults",
    )
    session = root / "session"
    make_sample_session(session, design=design)
    text = (session / "session.toml").read_text(encoding="utf-8")
    head, sep, rest = text.partition("[[drives]]")
    first = rest.split("[[drives]]")[0]
    (session / "session.toml").write_text(head + sep + first, encoding="utf-8")
    shutil.rmtree(session / "raw" / "P02-mild")
    base = Base(session, root / "baseline")
    res = invoke(["run", str(session), "--out", str(base.out), "--no-reports", "-q"])
    if res.code != 0:
        raise RuntimeError(f"the clean run of the tiny session failed ({res.code}):\n{res.output}")
    return base


# ====================================================================== running msdata
@dataclass
class Result:
    """What one command did."""

    code: int
    output: str
    traceback: str = ""


def invoke(args: list[str], cwd: Path | None = None) -> Result:
    """``msdata ARGS`` in this process (typer's CliRunner), in ``cwd``."""
    from typer.testing import CliRunner

    import msdata.cli.inspect  # registers `msdata inspect`
    import msdata.cli.run  # noqa: F401  (registers `msdata run` and `msdata report`)
    from msdata.cli import app

    with contextlib.chdir(cwd) if cwd else contextlib.nullcontext():
        res = CliRunner().invoke(app, args)
    tb = ""
    if res.exception is not None and not isinstance(res.exception, SystemExit):
        tb = "".join(traceback.format_exception(res.exception))
    return Result(res.exit_code, res.output, tb)


def msdata_cmd(*args: str) -> list[str]:
    """The command line of ``msdata ARGS`` in a fresh process."""
    return [sys.executable, "-m", "msdata", *args]


INTERRUPTIBLE = (
    "import os, signal, sys; signal.signal(signal.SIGINT, signal.SIG_DFL); os.execv(sys.executable, "
    "[sys.executable, *sys.argv[1:]])"
)
"""A trampoline that gives the command it runs the default SIGINT disposition: a process started in the
background of a script (CI, check-quickstart) inherits SIGINT *ignored*, and Python then installs no
KeyboardInterrupt handler, so a Ctrl-C case would test nothing (the run went on and exited 0)."""


def interruptible(cmd: list[str]) -> list[str]:
    """``cmd`` (a Python command line: ``sys.executable`` and its arguments) started with SIGINT at its
    default, as from a terminal, whatever this process inherited."""
    return [sys.executable, "-c", INTERRUPTIBLE, *cmd[1:]]


def run_process(args: list[str], timeout_s: float = 300.0, **kw: object) -> Result:
    """``msdata ARGS`` in a fresh process (CI set: no progress bar)."""
    env = {**os.environ, "CI": "true"}
    res = subprocess.run(
        msdata_cmd(*args), capture_output=True, text=True, timeout=timeout_s, env=env, check=False, **kw
    )  # type: ignore[call-overload]
    return Result(res.returncode, res.stdout + res.stderr)


# ====================================================================== a case's folder
@dataclass
class Work:
    """One case's copy of the base: ``session`` (the inputs) and ``out`` (the earlier outputs)."""

    root: Path
    session: Path
    out: Path
    base: Base
    notes: dict[str, object] = field(default_factory=dict)

    def path(self, rel: Path | str) -> Path:
        return self.session / rel

    def manifest(self, old: str, new: str) -> None:
        """Replace ``old`` (which must occur) by ``new`` in the copy's session.toml."""
        p = self.session / "session.toml"
        text = p.read_text(encoding="utf-8")
        if old not in text:
            raise RuntimeError(f"{old!r} not in the manifest")
        p.write_text(text.replace(old, new, 1), encoding="utf-8")

    def run(self, *args: str) -> list[str]:
        """``run SESSION --out OUT --no-reports ARGS``."""
        return ["run", str(self.session), "--out", str(self.out), "--no-reports", *args]


def new_work(root: Path, base: Base) -> Work:
    root.mkdir(parents=True, exist_ok=True)
    work = Work(root, root / "session", root / "out", base)
    shutil.copytree(base.session, work.session, symlinks=True)
    shutil.copytree(base.out, work.out, symlinks=True)
    return work


def snapshot(folder: Path, skip: tuple[str, ...] = ()) -> dict[str, str]:
    """SHA-256 of every file below ``folder`` (hidden ones too) by relative path."""
    out: dict[str, str] = {}
    if not folder.exists():
        return out
    for p in sorted(folder.rglob("*")):
        rel = p.relative_to(folder)
        if rel.parts and rel.parts[0] in skip:
            continue
        if p.is_symlink():
            out[str(rel)] = f"link:{p.readlink()}"
        elif p.is_file():
            try:
                out[str(rel)] = hashlib.sha256(p.read_bytes()).hexdigest()
            except OSError as err:
                out[str(rel)] = f"unreadable: {err.strerror}"
    return out


# ====================================================================== file faults
def edit_lines(path: Path, fn: Callable[[list[str]], list[str]]) -> None:
    """Rewrite a text file line by line (``fn`` gets and returns the lines without newlines)."""
    lines = path.read_text(encoding="utf-8").split("\n")
    path.write_text("\n".join(fn(lines)), encoding="utf-8")


def xsens_table(path: Path) -> tuple[list[str], list[str], list[list[str]]]:
    """(comment lines, column names, rows of cells) of a tab-delimited Xsens export."""
    lines = path.read_text(encoding="utf-8").split("\n")
    k = next(i for i, ln in enumerate(lines) if not ln.startswith("//"))
    rows = [ln.split("\t") for ln in lines[k + 1 :] if ln.strip()]
    return lines[:k], lines[k].split("\t"), rows


def write_xsens_table(path: Path, comments: list[str], cols: list[str], rows: list[list[str]]) -> None:
    path.write_text("\n".join([*comments, "\t".join(cols), *("\t".join(r) for r in rows)]) + "\n", "utf-8")


def set_cells(path: Path, column: str, values: dict[int, str]) -> None:
    """Set data rows (0-based) of one column of the Xsens export."""
    comments, cols, rows = xsens_table(path)
    j = cols.index(column)
    for i, v in values.items():
        rows[i][j] = v
    write_xsens_table(path, comments, cols, rows)


def findings_of(out: Path) -> pd.DataFrame:
    return pd.read_csv(out / "findings.csv")


def has_finding(out: Path, code: str, stream: str | None = None, severity: str | None = None) -> bool:
    f = findings_of(out)
    sel = f["code"] == code
    if stream is not None:
        sel &= f["stream"] == stream
    if severity is not None:
        sel &= f["severity"] == severity
    return bool(sel.any())


def metrics_of(out: Path) -> pd.DataFrame:
    return pd.read_parquet(out / "metrics.parquet")


def same_numbers(a: pd.DataFrame, b: pd.DataFrame, cols: list[str], rtol: float) -> list[str]:
    """Problems where the columns of two metrics tables differ by more than ``rtol`` (relative)."""
    bad = []
    for c in cols:
        x, y = a[c].to_numpy(dtype=float), b[c].to_numpy(dtype=float)
        if x.shape != y.shape or not np.allclose(x, y, rtol=rtol, atol=1e-12, equal_nan=True):
            bad.append(f"{c}: {x.tolist()} vs the clean run's {y.tolist()}")
    return bad


# ====================================================================== the cases
Prepared = list[str] | Callable[[], Result]
"""What a case's ``prepare`` returns: ``msdata`` arguments run in this process, or a function that runs
the command itself (fresh processes, signals) after the snapshots are taken."""


@dataclass(frozen=True)
class Case:
    """One fault.

    Attributes
    ----------
    name, fault
        Identifier and the fault in words.
    expect
        The exit code msdata must give.
    keywords
        Words the output must hold (case-insensitive).
    prepare
        Applies the fault to the case's copy and says what to run (:data:`Prepared`).
    check
        Further checks after the run (problems as sentences).
    handled
        True: the run must analyse and report the fault (a finding); False: refuse it with a message.
    outputs_unchanged
        The earlier outputs in ``work.out`` must stay byte for byte (lock files aside).
    cwd
        Folder to run in (default: the current one).
    """

    name: str
    fault: str
    expect: int
    keywords: tuple[str, ...]
    prepare: Callable[[Work], Prepared]
    check: Callable[[Work, Result], list[str]] | None = None
    handled: bool = False
    outputs_unchanged: bool = True
    cwd: Callable[[Work], Path] | None = None


CASES: list[Case] = []


def case(
    name: str,
    fault: str,
    expect: int,
    keywords: tuple[str, ...] = (),
    *,
    handled: bool = False,
    outputs_unchanged: bool | None = None,
    check: Callable[[Work, Result], list[str]] | None = None,
    cwd: Callable[[Work], Path] | None = None,
) -> Callable[[Callable[[Work], Prepared]], Callable[[Work], Prepared]]:
    """Register the decorated ``prepare`` function as a case."""

    def register(fn: Callable[[Work], Prepared]) -> Callable[[Work], Prepared]:
        unchanged = (not handled and expect != 0) if outputs_unchanged is None else outputs_unchanged
        CASES.append(Case(name, fault, expect, keywords, fn, check, handled, unchanged, cwd))
        return fn

    return register


# ---------------------------------------------------------------------- cache keys
def _fresh_equal(work: Work, _res: Result) -> list[str]:
    """The outputs equal a fresh run (--force, new folder) and provenance hashes the files as they are."""
    fresh = work.root / "fresh"
    res = invoke(["run", str(work.session), "--out", str(fresh), "--no-reports", "-q", "--force"])
    if res.code not in (0, 1):
        return [f"the fresh run failed ({res.code}): {res.output[-500:]}"]
    cols = [c for c in metrics_of(fresh).columns if c.startswith(("rms_", "msi_", "corr_", "mean_"))]
    problems = same_numbers(metrics_of(work.out), metrics_of(fresh), cols, rtol=0.0)
    prov = json.loads((work.out / "provenance.json").read_text(encoding="utf-8"))
    for rel, digest in prov["inputs"].items():
        p = work.session / rel
        if p.is_file() and hashlib.sha256(p.read_bytes()).hexdigest() != digest:
            problems.append(f"provenance.json holds an old hash of {rel}")
    return problems


def _seed(work: Work) -> None:
    """A first run into ``work.out`` (fills the cache the case then has to invalidate)."""
    res = invoke(work.run("-q"))
    if res.code not in (0, 1):
        raise RuntimeError(f"seeding run failed ({res.code}): {res.output[-800:]}")


@case(
    "cache_sidecar",
    "the sidecar column map edited (unit g -> m/s2) after a run",
    0,
    ("1 drives computed",),
    handled=True,
    outputs_unchanged=False,
    check=_fresh_equal,
)
def _cache_sidecar(work: Work) -> Prepared:
    work.manifest('gia_source = "vehicle"', 'gia_source = "head_acc"')
    _seed(work)
    p = work.path(SIDECAR)
    p.write_text(p.read_text(encoding="utf-8").replace('unit = "g"', 'unit = "m/s2"'), encoding="utf-8")
    return work.run()


IC3_MAP = """[[stream]]
name = "intersense"
time = { column = "TimeStamp", unit = "s" }
euler = { columns = ["Yaw", "Pitch", "Roll"], order = "ZYX", unit = "deg" }
reference_frame = "NED"
sensor_axes = "FRD"
"""


@case(
    "cache_columns_file",
    "the options.columns map file edited (pitch and roll swapped) after a run",
    0,
    ("1 drives computed",),
    handled=True,
    outputs_unchanged=False,
    check=_fresh_equal,
)
def _cache_columns(work: Work) -> Prepared:
    (work.session / "maps").mkdir()
    (work.session / "maps" / "ic3.toml").write_text(IC3_MAP, encoding="utf-8")
    work.manifest('options = { preset = "intersense_ic3" }', 'options = { columns = "maps/ic3.toml" }')
    _seed(work)
    p = work.session / "maps" / "ic3.toml"
    p.write_text(IC3_MAP.replace('"Pitch", "Roll"', '"Roll", "Pitch"'), encoding="utf-8")
    return work.run()


@case(
    "cache_analysis",
    "the manifest's [analysis] max_gap_s edited after a run",
    0,
    ("1 drives computed",),
    handled=True,
    outputs_unchanged=False,
    check=_fresh_equal,
)
def _cache_analysis(work: Work) -> Prepared:
    _seed(work)
    work.manifest("max_gap_s = 0.1", "max_gap_s = 0.02")
    return work.run()


def _reused_identical(work: Work, _res: Result) -> list[str]:
    now = metrics_of(work.out)
    before = work.notes["metrics"]
    assert isinstance(before, pd.DataFrame)
    return [] if now.equals(before) else ["a rerun with the same inputs changed the metrics"]


@case(
    "cache_reuse",
    "a second run with the same inputs (control: the cache is used)",
    0,
    ("0 drives computed, 1 reused",),
    handled=True,
    outputs_unchanged=False,
    check=_reused_identical,
)
def _cache_reuse(work: Work) -> Prepared:
    _seed(work)
    work.notes["metrics"] = metrics_of(work.out)
    return work.run()


# ---------------------------------------------------------------------- output folder safety
@case("out_session_folder", "--out is the session folder", 2, ("session folder", "--force"))
def _out_session(work: Work) -> Prepared:
    work.out = work.session
    return work.run()


@case("out_holds_inputs", "--out is the folder holding the recordings", 2, ("holds input files",))
def _out_inputs(work: Work) -> Prepared:
    work.out = work.session / "raw"
    return work.run()


@case(
    "out_foreign_folder",
    "--out is a non-empty folder that is not an msdata output",
    2,
    ("not an msdata output", "thesis.docx"),
)
def _out_foreign(work: Work) -> Prepared:
    work.out = work.root / "mine"
    work.out.mkdir()
    (work.out / "thesis.docx").write_bytes(b"my thesis")
    (work.out / ".notes.tmp.txt").write_text("notes", encoding="utf-8")
    return work.run()


@case("out_is_a_file", "--out names an existing file", 2, ("not a folder",))
def _out_file(work: Work) -> Prepared:
    work.out = work.root / "afile"
    work.out.write_text("x", encoding="utf-8")
    return work.run()


USER_FILES = {
    ".notes.tmp.txt": "my notes",
    "signals/.draft.tmp": "draft",
    "mine.tmp.csv": "a,b",
    ".msdata-tmp-4000000-thesis.tex": "my thesis",  # named like an old temporary of a dead pid
    "signals/.msdata-tmp-0123456789abcdef-notes.txt": "notes",  # like a temporary; not in the ledger
    ".cache/drive-P01-mild-0123456789abcdef0123.zip": "mine",  # like a cache entry; msdata did not make it
}

KILLED_WRITER = """
import os, sys
from pathlib import Path
from msdata.fileio import atomic_path
cm = atomic_path(Path(sys.argv[1]) / "metrics.csv")
cm.__enter__().write_text("half")
print(next(Path(sys.argv[1]).glob(".msdata-tmp-*-metrics.csv")), flush=True)
os._exit(0)  # killed while writing: its temporary stays, recorded in the ledger
"""


def _user_files_kept(work: Work, _res: Result) -> list[str]:
    problems = [
        f"{rel} was changed or deleted"
        for rel, text in USER_FILES.items()
        if not (work.out / rel).is_file() or (work.out / rel).read_text(encoding="utf-8") != text
    ]
    dead = work.notes.get("dead")
    if isinstance(dead, Path) and dead.exists():
        problems.append("a dead run's temporary was not cleaned up")
    return problems


@case(
    "out_user_tmp_files",
    "user files named like temporaries (.x.tmp*) inside an msdata output",
    0,
    handled=True,
    outputs_unchanged=False,
    check=_user_files_kept,
)
def _out_user_tmp(work: Work) -> Prepared:
    for rel, text in USER_FILES.items():
        (work.out / rel).parent.mkdir(parents=True, exist_ok=True)
        (work.out / rel).write_text(text, encoding="utf-8")
    res = subprocess.run(
        [sys.executable, "-c", KILLED_WRITER, str(work.out)], capture_output=True, text=True, check=True
    )
    work.notes["dead"] = Path(res.stdout.strip())
    return [*work.run(), "--force"]  # --force recomputes every drive (and prunes the cache)


def _thesis_kept(work: Work, _res: Result) -> list[str]:
    ok = (work.out / "thesis.docx").read_bytes() == b"my thesis" and (work.out / "metrics.csv").is_file()
    draft = work.out / ".msdata-tmp-99999999-draft.txt"
    kept = draft.is_file() and draft.read_text(encoding="utf-8") == "draft"
    return ([] if ok else ["--force lost the user's file or wrote no outputs"]) + (
        [] if kept else ["--force deleted the user's .msdata-tmp-99999999-draft.txt"]
    )


@case(
    "out_force",
    "--force into a non-empty folder that is not an msdata output",
    0,
    handled=True,
    outputs_unchanged=False,
    check=_thesis_kept,
)
def _out_force(work: Work) -> Prepared:
    work.out = work.root / "mine"
    work.out.mkdir()
    (work.out / "thesis.docx").write_bytes(b"my thesis")
    (work.out / ".msdata-tmp-99999999-draft.txt").write_text("draft", encoding="utf-8")
    return [*work.run(), "--force"]


# ---------------------------------------------------------------------- the lock
HOLD = """
import sys, time
from pathlib import Path
from msdata.outdir import OutputLock
with OutputLock(Path(sys.argv[1]), command="another msdata run"):
    print("locked", flush=True)
    try:
        time.sleep(float(sys.argv[2]))
    except KeyboardInterrupt:
        pass
"""


def start_holder(out: Path, seconds: float) -> subprocess.Popen[str]:
    """A process holding the lock of ``out`` for ``seconds`` (returns once it holds it)."""
    proc = subprocess.Popen(
        interruptible([sys.executable, "-c", HOLD, str(out), str(seconds)]), stdout=subprocess.PIPE, text=True
    )
    assert proc.stdout is not None
    if proc.stdout.readline().strip() != "locked":
        proc.kill()
        raise RuntimeError("the lock holder did not start")
    return proc


def stop(proc: subprocess.Popen[str], sig: int = signal.SIGINT) -> None:
    """End a helper process (``sig`` first, SIGKILL after 30 s)."""
    if proc.poll() is None:
        proc.send_signal(sig)
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def _names_holder(work: Work, res: Result) -> list[str]:
    pid = work.notes.get("holder")
    return [] if f"pid {pid}" in res.output else [f"the message does not name the holder (pid {pid})"]


@case(
    "lock_second_run",
    "a second run into an --out another run is writing",
    2,
    ("in use by another msdata run", "--wait"),
    check=_names_holder,
)
def _lock_busy(work: Work) -> Prepared:
    def go() -> Result:
        holder = start_holder(work.out, 120)
        work.notes["holder"] = holder.pid
        try:
            return invoke(work.run())
        finally:
            stop(holder)

    return go


def _waited(work: Work, res: Result) -> list[str]:
    ok = work.notes.get("holder_rc") == 0 and (work.out / "metrics.csv").is_file()
    return [] if ok else ["--wait did not wait for the holder to finish, or wrote no outputs"]


@case(
    "lock_wait",
    "a second run with --wait while another run holds --out for 3 s",
    0,
    ("waiting",),
    handled=True,
    outputs_unchanged=False,
    check=_waited,
)
def _lock_wait(work: Work) -> Prepared:
    def go() -> Result:
        holder = start_holder(work.out, 3)
        try:
            res = invoke([*work.run(), "--wait"])
            work.notes["holder_rc"] = holder.wait(timeout=60)
            return res
        finally:
            stop(holder)

    return go


@case(
    "lock_stale",
    "the lock file left by a run killed with SIGKILL",
    0,
    ("took over",),
    handled=True,
    outputs_unchanged=False,
    check=_names_holder,
)
def _lock_stale(work: Work) -> Prepared:
    holder = start_holder(work.out, 120)
    work.notes["holder"] = holder.pid
    stop(holder, signal.SIGKILL)
    return work.run()


# ---------------------------------------------------------------------- signals
def children_map() -> dict[int, list[int]]:
    """Parent pid -> child pids of every process (Linux ``/proc``; empty without it)."""
    from msdata.fileio import process_parents

    kids: dict[int, list[int]] = {}
    for pid, ppid in (process_parents() or {}).items():
        kids.setdefault(ppid, []).append(pid)
    return kids


def descendants(pid: int) -> set[int]:
    """Every process below ``pid``."""
    kids, out, todo = children_map(), set(), [pid]
    while todo:
        for c in kids.get(todo.pop(), []):
            if c not in out:
                out.add(c)
                todo.append(c)
    return out


def alive(pids: set[int]) -> set[int]:
    from msdata.fileio import pid_alive

    return {p for p in pids if pid_alive(p)}


def wait_for(cond: Callable[[], bool], timeout_s: float, poll_s: float = 0.05) -> bool:
    """Poll ``cond`` until true or ``timeout_s`` passed."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(poll_s)
    return cond()


def signal_run(work: Work, sig: int) -> Result:
    """``msdata run --jobs 2 --force`` (reports on; started :func:`interruptible`, as from a terminal)
    sent ``sig`` half a second after its first worker started (the drive's analysis, then the reports,
    are still to come: seconds of work); records the processes still alive 5 s later and whatever was
    written into --out after they ended. (Not two workers: the pool starts its second worker only when a
    task finds none idle, which can be at the reports, near the end of the tiny run.)"""
    env = {**os.environ, "CI": "true"}
    cmd = interruptible(
        msdata_cmd("run", str(work.session), "--out", str(work.out), "--jobs", "2", "--force")
    )
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    family: set[int] = set()
    try:
        started = wait_for(lambda: bool(workers_of(proc.pid)) or proc.poll() is not None, 180)
        time.sleep(0.5)  # the first worker is busy with the drive now
        family = descendants(proc.pid)
        if not started or proc.poll() is not None:
            raise RuntimeError("the run ended before its workers could be seen")
        os.kill(proc.pid, sig)
        output, _ = proc.communicate(timeout=120)
        wait_for(lambda: not alive(family), 5.0)
        work.notes["left"] = sorted(alive(family))
        before = snapshot(work.out, skip=LOCK_FILES)
        time.sleep(1.5)
        work.notes["written_after"] = sorted(
            k for k, v in snapshot(work.out, skip=LOCK_FILES).items() if before.get(k) != v
        )
        return Result(proc.returncode, output)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
        for p in alive(family):  # never leave a process of ours behind, whatever the outcome
            with contextlib.suppress(ProcessLookupError):
                os.kill(p, signal.SIGKILL)


def workers_of(pid: int) -> set[int]:
    """The worker processes of a run: the grandchildren of its main process (forked by the fork
    server, its child; the resource tracker has no children)."""
    kids = children_map()
    return {w for c in kids.get(pid, []) for w in kids.get(c, [])}


def kill_workers_run(work: Work, times: int) -> Result:
    """``msdata run --jobs 2 --no-reports --force`` whose worker processes are SIGKILLed (as the
    out-of-memory killer would) once they compute, ``times`` times (each time the new ones)."""
    env = {**os.environ, "CI": "true"}
    cmd = msdata_cmd(
        "run", str(work.session), "--out", str(work.out), "--jobs", "2", "--no-reports", "--force"
    )
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    killed: set[int] = set()

    def fresh() -> set[int]:
        return workers_of(proc.pid) - killed

    try:
        for _ in range(times):
            if not wait_for(lambda: bool(fresh()) or proc.poll() is not None, 180, 0.01):
                raise RuntimeError("no worker process appeared")
            if proc.poll() is not None:
                raise RuntimeError("the run ended before its workers could be killed")
            new = fresh()
            for w in new:
                with contextlib.suppress(ProcessLookupError):
                    os.kill(w, signal.SIGKILL)
            killed.update(new)
        output, _ = proc.communicate(timeout=300)
        return Result(proc.returncode, output)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()


def _retried(work: Work, _res: Result) -> list[str]:
    f = findings_of(work.out)
    problems = [] if (f["code"] == "worker_died").any() else ["no worker_died finding"]
    head = metrics_of(work.out)["rms_head_roll_deg"]
    return problems + ([] if np.isfinite(head).all() else ["the retried drive has no head-roll RMS"])


@case(
    "signal_worker_killed",
    "the worker analysing the drive SIGKILLed once (the out-of-memory killer): retried",
    0,
    handled=True,
    outputs_unchanged=False,
    check=_retried,
)
def _worker_killed(work: Work) -> Prepared:
    return lambda: kill_workers_run(work, 1)


def _failed_clearly(work: Work, _res: Result) -> list[str]:
    f = findings_of(work.out)
    bad = f[(f["code"] == "drive_failed") & f["message"].str.contains("died twice", regex=False)]
    return [] if len(bad) == 1 else ["no drive_failed finding saying the worker died twice"]


@case(
    "signal_worker_killed_twice",
    "the worker analysing the drive SIGKILLed, and again on the retry: a failed drive, exit 1",
    1,
    ("died twice", "P01-mild"),
    handled=True,
    outputs_unchanged=False,
    check=_failed_clearly,
)
def _worker_killed_twice(work: Work) -> Prepared:
    return lambda: kill_workers_run(work, 2)


def _died_with_run(work: Work, signalled: Result) -> list[str]:
    from msdata.fileio import is_temporary

    problems = []
    if work.notes.get("left"):
        problems.append(f"processes of the run still alive 5 s after it ended: {work.notes['left']}")
    if work.notes.get("written_after"):
        problems.append(f"written into --out after the run ended: {work.notes['written_after']}")
    if signalled.code in (128 + signal.SIGINT, 128 + signal.SIGTERM):  # a SIGKILLed run cleans nothing up
        left = sorted(str(p.relative_to(work.out)) for p in work.out.rglob("*") if is_temporary(p))
        if left:
            problems.append(f"temporaries the interrupted run left (its killed workers'): {left}")
    res = invoke(work.run("-q"))
    prov = json.loads((work.out / "provenance.json").read_text(encoding="utf-8"))
    if res.code != 0 or prov.get("complete") is not True:
        problems.append(f"the rerun did not complete the outputs ({res.code}): {res.output[-400:]}")
    return problems


@case(
    "signal_sigkill",
    "SIGKILL of the main process of msdata run --jobs 2",
    -signal.SIGKILL,
    handled=True,
    outputs_unchanged=False,
    check=_died_with_run,
)
def _sigkill(work: Work) -> Prepared:
    return lambda: signal_run(work, signal.SIGKILL)


@case(
    "signal_sigterm",
    "SIGTERM of the main process of msdata run --jobs 2",
    128 + signal.SIGTERM,
    ("interrupted (SIGTERM)", "resume"),
    outputs_unchanged=False,
    check=_died_with_run,
)
def _sigterm(work: Work) -> Prepared:
    return lambda: signal_run(work, signal.SIGTERM)


@case(
    "signal_sigint",
    "SIGINT (Ctrl-C) of the main process of msdata run --jobs 2",
    128 + signal.SIGINT,
    ("interrupted (SIGINT)", "run the same command again to resume"),
    outputs_unchanged=False,
    check=_died_with_run,
)
def _sigint(work: Work) -> Prepared:
    return lambda: signal_run(work, signal.SIGINT)


# ---------------------------------------------------------------------- impossible values and repairs
def _finding(code: str, stream: str, severity: str | None = None) -> Callable[[Work, Result], list[str]]:
    def check(work: Work, _res: Result) -> list[str]:
        if not has_finding(work.out, code, stream, severity):
            return [f"no {code!r} finding for {stream} in findings.csv"]
        head = metrics_of(work.out)["rms_head_roll_deg"]
        return [] if np.isfinite(head).all() else ["the head-roll RMS is NaN"]

    return check


@case(
    "values_xsens_inf",
    "1e308, inf and -inf in Acc and Gyr cells of the Xsens export",
    0,
    handled=True,
    outputs_unchanged=False,
    check=_finding("impossible_values", "vehicle_imu", "warning"),
)
def _xsens_inf(work: Work) -> Prepared:
    set_cells(work.path(MTIG), "Acc_X", {100: "1e308", 101: "-1e308"})
    set_cells(work.path(MTIG), "Gyr_Z", {200: "inf", 201: "-inf", 202: "150"})
    return work.run()


@case(
    "values_ic3_yaw",
    "a yaw of 1e308° and one of 720° in the IC3 file",
    0,
    handled=True,
    outputs_unchanged=False,
    check=_finding("impossible_values", "head_orientation[driver]", "warning"),
)
def _ic3_yaw(work: Work) -> Prepared:
    def fn(lines: list[str]) -> list[str]:
        for row, v in ((50, "1e308"), (60, "720")):
            cells = lines[row + 1].split(",")
            cells[1] = v
            lines[row + 1] = ",".join(cells)
        return lines

    edit_lines(work.path(IC3), fn)
    return work.run()


def _same_as_clean(code: str, stream: str) -> Callable[[Work, Result], list[str]]:
    def check(work: Work, _res: Result) -> list[str]:
        problems = [] if has_finding(work.out, code, stream) else [f"no {code!r} finding for {stream}"]
        a, b = metrics_of(work.out), metrics_of(work.base.out)
        cols = ["duration_s", "start_s", "end_s", "rms_head_roll_deg", "msi_peak_pct__wada2018"]
        return problems + same_numbers(a, b, cols, rtol=1e-9)

    return check


@case(
    "values_clock_jump",
    "SampleTimeFine jumps +600 s in the middle while PacketCounter is continuous",
    0,
    handled=True,
    outputs_unchanged=False,
    check=_same_as_clean("clock_jump", "vehicle_imu"),
)
def _clock_jump(work: Work) -> Prepared:
    comments, cols, rows = xsens_table(work.path(MTIG))
    j = cols.index("SampleTimeFine")
    for r in rows[len(rows) // 2 :]:
        r[j] = str((int(r[j]) + 6_000_000) % 2**32)
    write_xsens_table(work.path(MTIG), comments, cols, rows)
    return work.run()


@case(
    "values_zero_quat",
    "all-zero Quat_q0..q3 columns beside valid Roll/Pitch/Yaw in the Xsens export",
    0,
    handled=True,
    outputs_unchanged=False,
    check=_same_as_clean("orientation_fallback", "vehicle_imu"),
)
def _zero_quat(work: Work) -> Prepared:
    comments, cols, rows = xsens_table(work.path(MTIG))
    cols += ["Quat_q0", "Quat_q1", "Quat_q2", "Quat_q3"]
    for r in rows:
        r += ["0", "0", "0", "0"]
    write_xsens_table(work.path(MTIG), comments, cols, rows)
    return work.run()


def _close_to_clean(code: str, stream: str, rtol: float) -> Callable[[Work, Result], list[str]]:
    """The finding, and the run metrics within ``rtol`` of the clean run's (an estimate replaced a
    recorded quantity: the run MSI peaks, tiny in a 10 s run, move most, by up to 4 %)."""

    def check(work: Work, _res: Result) -> list[str]:
        problems = [] if has_finding(work.out, code, stream) else [f"no {code!r} finding for {stream}"]
        a, b = metrics_of(work.out), metrics_of(work.base.out)
        cols = ["duration_s", "rms_lat_acc_m_s2", "rms_head_roll_deg", "msi_peak_pct__wada2018"]
        return problems + same_numbers(a, b, cols, rtol=rtol)

    return check


@case(
    "values_no_orientation",
    "the Xsens export without its Roll/Pitch/Yaw columns: acc + gyro only",
    0,
    handled=True,
    outputs_unchanged=False,
    check=_close_to_clean("orientation_estimated", "vehicle_imu", rtol=0.05),
)
def _no_orientation(work: Work) -> Prepared:
    comments, cols, rows = xsens_table(work.path(MTIG))
    keep = [j for j, c in enumerate(cols) if c not in ("Roll", "Pitch", "Yaw")]
    write_xsens_table(
        work.path(MTIG), comments, [cols[j] for j in keep], [[r[j] for j in keep] for r in rows]
    )
    return work.run()


@case(
    "values_unused_sensor_broken",
    "the head accelerometer file (used by no metric) is garbage",
    0,
    handled=True,
    outputs_unchanged=False,
    check=_finding("file_unreadable", "head_acc[driver]", "warning"),
)
def _unused_broken(work: Work) -> Prepared:
    work.path(WAA).write_text("time_ms,ax_g,ay_g,az_g\n1,2,3\nthis is not a number,1,1,1\n", "utf-8")
    return work.run()


# ---------------------------------------------------------------------- checked before anything runs
@case("check_dir_as_file", "a data file replaced by a folder", 2, ("is a folder", "ic3_driver.csv"))
def _dir_as_file(work: Work) -> Prepared:
    work.path(IC3).unlink()
    work.path(IC3).mkdir()
    (work.path(IC3) / "x.csv").write_text("a\n", encoding="utf-8")
    return work.run()


@case("check_symlink_loop", "a data file that is a symbolic link loop", 2, ("symbolic link loop", "mtig.txt"))
def _symlink_loop(work: Work) -> Prepared:
    p = work.path(MTIG)
    p.unlink()
    p.symlink_to(p.with_name("loop.txt"))
    p.with_name("loop.txt").symlink_to(p)
    return work.run()


@case("check_broken_link", "a data file that is a broken symbolic link", 2, ("broken symbolic link",))
def _broken_link(work: Work) -> Prepared:
    p = work.path(IC3)
    p.unlink()
    p.symlink_to(work.root / "nowhere.csv")
    return work.run()


@case("check_missing_file", "a data file that does not exist", 2, ("file not found", "ic3_driver.csv"))
def _missing(work: Work) -> Prepared:
    work.path(IC3).unlink()
    return work.run()


def _unreadable_run(work: Work, prefix: list[str]) -> Result:
    """The run in a fresh process (``prefix``: how to start it) while the file has mode 000."""
    target = work.path(IC3)
    mode = None if target.is_symlink() else target.stat().st_mode
    if mode is not None:
        target.chmod(0o000)
    try:
        cmd = [*prefix, *msdata_cmd("run", str(work.session), "--out", str(work.out), "--no-reports")]
        env = {**os.environ, "CI": "true"}
        res = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=env, check=False)
    finally:
        if mode is not None:
            target.chmod(mode)
    return Result(res.returncode, res.stdout + res.stderr)


@case(
    "check_unreadable",
    "a data file that cannot be read (no read permission)",
    2,
    ("cannot be read", "ic3_driver.csv"),
)
def _unreadable(work: Work) -> Prepared:
    """Root reads any file: as root the process runs without the capabilities that allow it
    (``setpriv``), or, without ``setpriv``, the file is a link to ``/proc/self/mem``, whose first byte
    nobody can read (EIO)."""
    prefix: list[str] = []
    if os.geteuid() == 0 and shutil.which("setpriv"):
        caps = "-dac_override,-dac_read_search"
        prefix = ["setpriv", f"--inh-caps={caps}", f"--bounding-set={caps}"]
    elif os.geteuid() == 0:
        work.path(IC3).unlink()
        work.path(IC3).symlink_to("/proc/self/mem")
    return lambda: _unreadable_run(work, prefix)


@case(
    "check_format_typo", "format = 'xsense' (a typo) in the manifest", 2, ("xsense", "did you mean 'xsens'")
)
def _format_typo(work: Work) -> Prepared:
    work.manifest('format = "xsens"', 'format = "xsense"')
    return work.run()


@case(
    "check_params_cli",
    "-p wada2019 (a typo) over good earlier outputs",
    2,
    ("wada2019", "did you mean 'wada2018'", "--params"),
)
def _params_cli(work: Work) -> Prepared:
    return [*work.run(), "-p", "wada2019"]


@case(
    "check_params_misc",
    "-p inoue2025_misc: a set of the MISC model, not the MSI the analysis computes",
    2,
    ("inoue2025_misc", "not the MSI"),
)
def _params_misc(work: Work) -> Prepared:
    return [*work.run(), "-p", "inoue2025_misc"]


@case(
    "check_params_manifest",
    "params = ['wada2019'] in the manifest's [analysis]",
    2,
    ("wada2019", "did you mean 'wada2018'", "[analysis] params"),
)
def _params_manifest(work: Work) -> Prepared:
    work.manifest('params = ["wada2018", "wada2018_driver"]', 'params = ["wada2019"]')
    return work.run()


@case(
    "check_reader_option",
    "options = { presets = ... } (a typo) for the IC3 sensor",
    2,
    ("presets", "did you mean 'preset'"),
)
def _reader_option(work: Work) -> Prepared:
    work.manifest('options = { preset = "intersense_ic3" }', 'options = { presets = "intersense_ic3" }')
    return work.run()


@case(
    "check_manifest_key", "'passanger' (a typo) as a drive key", 2, ("passanger", "did you mean 'passenger'")
)
def _manifest_key(work: Work) -> Prepared:
    work.manifest('passenger = "P02"', 'passanger = "P02"')
    return work.run()


@case("check_analysis_key", "'rate = 100.0' instead of rate_hz in [analysis]", 2, ("did you mean 'rate_hz'",))
def _analysis_key(work: Work) -> Prepared:
    work.manifest("rate_hz = 100.0", "rate = 100.0")
    return work.run()


@case("check_column_map", "the sidecar column map is not valid TOML", 2, ("column map", "invalid TOML"))
def _bad_map(work: Work) -> Prepared:
    work.path(SIDECAR).write_text('[[stream]]\nname = "waa"\nacc = { columns = [\n', encoding="utf-8")
    return work.run()


@case("check_utf16_data", "the IC3 file saved as UTF-16", 2, ("UTF-16", "re-save", "UTF-8"))
def _utf16_data(work: Work) -> Prepared:
    p = work.path(IC3)
    p.write_bytes(p.read_text(encoding="utf-8").encode("utf-16"))
    return work.run()


@case("check_utf16_manifest", "session.toml saved as UTF-16", 2, ("session.toml", "UTF-16", "re-save"))
def _utf16_manifest(work: Work) -> Prepared:
    p = work.session / "session.toml"
    p.write_bytes(p.read_text(encoding="utf-8").encode("utf-16"))
    return work.run()


# ---------------------------------------------------------------------- msdata run without a session
def _first_line(words: str) -> Callable[[Work, Result], list[str]]:
    def check(_work: Work, res: Result) -> list[str]:
        first = res.output.strip().splitlines()[0] if res.output.strip() else ""
        return [] if words in first else [f"the first line {first!r} does not say {words!r}"]

    return check


@case(
    "noarg_session_here",
    "msdata run without SESSION inside a session folder",
    0,
    ("./session.toml",),
    handled=True,
    check=_first_line("analysing ./session.toml"),
    cwd=lambda w: w.session,
)
def _noarg_here(work: Work) -> Prepared:
    return ["run", "--no-reports", "-q"]


def _sample_named(work: Work, res: Result) -> list[str]:
    problems = _first_line("bundled sample session")(work, res)
    empty = work.root / "empty"
    return problems + ([] if not any(empty.iterdir()) else ["msdata wrote into the current folder"])


@case(
    "noarg_elsewhere",
    "msdata run without SESSION in a folder without session.toml (-p typo: stops after the first line)",
    2,
    ("bundled sample session", "did you mean 'wada2018'"),
    check=_sample_named,
    cwd=lambda w: w.root / "empty",
)
def _noarg_elsewhere(work: Work) -> Prepared:
    (work.root / "empty").mkdir()
    return ["run", "-p", "wada2019", "--no-reports"]


# ---------------------------------------------------------------------- write errors, complete sets
def _limited(limit_bytes: int) -> Callable[[], None]:
    def pre() -> None:
        import resource

        resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))

    return pre


def _incomplete_refused(work: Work, _res: Result) -> list[str]:
    prov = json.loads((work.out / "provenance.json").read_text(encoding="utf-8"))
    problems = [] if prov.get("complete") is False else ["provenance.json does not mark the set incomplete"]
    rep = invoke(["report", str(work.out)])
    if rep.code != 2 or "incomplete" not in rep.output:
        problems.append(f"msdata report accepted the incomplete set ({rep.code}): {rep.output[-300:]}")
    return problems


@case(
    "write_disk_full",
    "writing fails (file size limit: like a full disk) during the run",
    3,
    ("cannot write the output file", "File too large", "incomplete"),
    outputs_unchanged=False,
    check=_incomplete_refused,
)
def _disk_full(work: Work) -> Prepared:
    args = [*work.run(), "--force"]
    return lambda: run_process(args, preexec_fn=_limited(48 * 1024))


@case(
    "report_incomplete",
    "msdata report on an output set whose run did not finish",
    2,
    ("incomplete", "provenance.json"),
)
def _report_incomplete(work: Work) -> Prepared:
    p = work.out / "provenance.json"
    prov = json.loads(p.read_text(encoding="utf-8"))
    prov["complete"] = False
    p.write_text(json.dumps(prov), encoding="utf-8")
    return ["report", str(work.out)]


# ---------------------------------------------------------------------- messages
def _line_named(line: int) -> Callable[[Work, Result], list[str]]:
    def check(work: Work, res: Result) -> list[str]:
        f = findings_of(work.out)
        msg = " ".join(f.loc[f["severity"] == "critical", "message"].astype(str))
        return [] if f"line {line}" in msg else [f"the critical finding does not name line {line}: {msg}"]

    return check


@case(
    "msg_csv_garbage",
    "'abc' in a numeric cell of the IC3 file (data row 100, line 101)",
    1,
    ("CRITICAL", "ic3_driver.csv"),
    handled=True,
    outputs_unchanged=False,
    check=_line_named(101),
)
def _csv_garbage(work: Work) -> Prepared:
    def fn(lines: list[str]) -> list[str]:
        cells = lines[100].split(",")
        cells[2] = "abc"
        lines[100] = ",".join(cells)
        return lines

    edit_lines(work.path(IC3), fn)
    return work.run()


@case(
    "msg_csv_extra_cells",
    "a row with two cells too many in the IC3 file (line 1001)",
    1,
    ("CRITICAL", "ic3_driver.csv"),
    handled=True,
    outputs_unchanged=False,
    check=_line_named(1001),
)
def _csv_extra(work: Work) -> Prepared:
    def fn(lines: list[str]) -> list[str]:
        lines[1000] += ",1,2"
        return lines

    edit_lines(work.path(IC3), fn)
    return work.run()


def _waa_datetimes(work: Work, bad_line: int | None) -> None:
    """The driver's head accelerometer logged with local date-times (ms, no zone) instead of its ms
    clock, read with a map whose format has no %f; ``bad_line`` gets a date in another layout."""
    import datetime as dt

    start = dt.datetime(2024, 5, 1, 9, 0, 0)

    def fn(lines: list[str]) -> list[str]:
        out = ["when" + lines[0][lines[0].index(",") :]]
        for ln in lines[1:]:
            if "," not in ln:  # the empty string after the last line end
                out.append(ln)
                continue
            ms, rest = ln.split(",", 1)
            when = start + dt.timedelta(milliseconds=float(ms))
            out.append(when.strftime("%Y-%m-%d %H:%M:%S.%f")[:-3] + "," + rest)
        if bad_line is not None:
            cells = out[bad_line - 1].split(",")
            cells[0] = (start + dt.timedelta(seconds=1)).strftime("%d.%m.%Y %H:%M:%S")
            out[bad_line - 1] = ",".join(cells)
        return out

    edit_lines(work.path(WAA), fn)
    text = work.path(SIDECAR).read_text(encoding="utf-8")
    time = (
        'time = { column = "when", unit = "datetime", format = "%Y-%m-%d %H:%M:%S", '
        'timezone = "Europe/Berlin" }'
    )
    work.path(SIDECAR).write_text(
        text.replace('time = { column = "time_ms", unit = "ms" }', time), encoding="utf-8"
    )
    work.manifest(
        'gia_source = "vehicle"', 'gia_source = "head_acc"'
    )  # so that the head accelerometer counts


@case(
    "msg_csv_datetime_format",
    "a date-time in another layout than the column map's format (the head accelerometer, line 101)",
    1,
    ("CRITICAL", "waa_driver.csv"),
    handled=True,
    outputs_unchanged=False,
    check=_line_named(101),
)
def _csv_datetime_format(work: Work) -> Prepared:
    _waa_datetimes(work, 101)
    return work.run()


def _no_numpy_repr(work: Work, res: Result) -> list[str]:
    text = res.output + (work.out / "findings.csv").read_text(encoding="utf-8")
    problems = [] if "np.float64" not in text else ["np.float64(...) in a message"]
    return problems + ([] if "backwards" in text else ["no finding says the times go backwards"])


@case(
    "msg_times_backwards",
    "two IC3 time stamps swapped (times go backwards)",
    1,
    ("CRITICAL",),
    handled=True,
    outputs_unchanged=False,
    check=_no_numpy_repr,
)
def _times_backwards(work: Work) -> Prepared:
    def fn(lines: list[str]) -> list[str]:
        lines[200], lines[201] = lines[201], lines[200]
        return lines

    edit_lines(work.path(IC3), fn)
    return work.run()


def _no_nan_label(_work: Work, res: Result) -> list[str]:
    bad = [ln for ln in res.output.splitlines() if " nan:" in ln or ln.strip().startswith("nan")]
    return [f"a drive label 'nan' in the summary: {bad}"] if bad else []


@case(
    "msg_no_nan_drive",
    "every drive fails (the vehicle export is binary garbage): no drive label nan",
    1,
    ("CRITICAL P01-mild",),
    handled=True,
    outputs_unchanged=False,
    check=_no_nan_label,
)
def _all_fail(work: Work) -> Prepared:
    work.path(MTIG).write_bytes(b"\x00\x01\x02garbage\xff" * 50)
    return work.run()


# ---------------------------------------------------------------------- round two (issue 26)
@case(
    "values_acc_92g",
    "Acc_Z = 900 m/s² (92 g) for 10 rows of the Xsens export",
    0,
    handled=True,
    outputs_unchanged=False,
    check=_finding("implausible_values", "vehicle_imu", "warning"),
)
def _acc_92g(work: Work) -> Prepared:
    set_cells(work.path(MTIG), "Acc_Z", dict.fromkeys(range(300, 310), "900"))
    return work.run()


def _frozen_masked(work: Work, _res: Result) -> list[str]:
    if not has_finding(work.out, "sensor_frozen", "head_orientation[driver]", "warning"):
        return ["no 'sensor_frozen' finding for the driver's head sensor"]
    return []


@case(
    "values_head_frozen",
    "the driver's head sensor repeats one row for 80 % of the drive (a frozen logger): masked, so the "
    "driver's run has too little head data (critical)",
    1,
    handled=True,
    outputs_unchanged=False,
    check=_frozen_masked,
)
def _head_frozen(work: Work) -> Prepared:
    def fn(lines: list[str]) -> list[str]:
        n = len(lines) - 1
        a, b = 1 + n // 10, 1 + (n * 9) // 10
        stamp = lines[a].split(",")
        for i in range(a + 1, b):
            cells = lines[i].split(",")
            lines[i] = ",".join([cells[0], *stamp[1:]])
        return lines

    edit_lines(work.path(IC3), fn)
    return work.run()


@case(
    "check_same_head_file",
    "the passenger's head file named for the driver too",
    2,
    ("ic3_passenger.csv", "driver", "passenger"),
)
def _same_head(work: Work) -> Prepared:
    work.manifest(f'"{IC3.as_posix()}"', f'"{(RAW / "ic3_passenger.csv").as_posix()}"')
    return work.run()


@case("check_path_escape", "a manifest path ../../../../etc/passwd", 2, ("climbs out", "recordings"))
def _path_escape(work: Work) -> Prepared:
    work.manifest(f'"{IC3.as_posix()}"', '"../../../../../../../../etc/passwd"')
    return work.run()


@case("check_deep_toml", "a manifest holding 100 000 nested arrays", 2, ("session.toml", "nested about"))
def _deep_toml(work: Work) -> Prepared:
    p = work.session / "session.toml"
    p.write_text(
        "x = " + "[" * 100_000 + "]" * 100_000 + "\n" + p.read_text(encoding="utf-8"), encoding="utf-8"
    )
    return work.run()


@case("check_rate_nan", "--rate-hz nan", 2, ("--rate-hz", "nan"))
def _rate_nan(work: Work) -> Prepared:
    return [*work.run(), "--rate-hz", "nan"]


@case("inspect_fifo", "msdata inspect on a named pipe (FIFO)", 2, ("FIFO", "not a regular file"))
def _inspect_fifo(work: Work) -> Prepared:
    fifo = work.root / "log.txt"
    os.mkfifo(fifo)
    return ["inspect", str(fifo)]


@case(
    "inspect_bit_flips", "msdata inspect on an Xsens export with a flipped high bit", 2, ("not UTF-8", "line")
)
def _inspect_flips(work: Work) -> Prepared:
    data = bytearray(work.path(MTIG).read_bytes())
    data[len(data) * 2 // 3] ^= 0x80
    flipped = work.root / "mtig.txt"
    flipped.write_bytes(bytes(data))
    return ["inspect", str(flipped)]


def _outside_untouched(work: Work, _res: Result) -> list[str]:
    outside = work.root / "elsewhere"
    names = sorted(p.name for p in outside.iterdir())
    return [] if names == ["mine.txt"] else [f"msdata wrote through the link: {names}"]


@case(
    "out_signals_symlink",
    "OUT/signals is a symbolic link to a folder outside the output folder",
    2,
    ("symbolic link", "signals"),
    check=_outside_untouched,
)
def _signals_link(work: Work) -> Prepared:
    outside = work.root / "elsewhere"
    outside.mkdir()
    (outside / "mine.txt").write_text("mine", encoding="utf-8")
    shutil.rmtree(work.out / "signals")
    (work.out / "signals").symlink_to(outside, target_is_directory=True)
    return [*work.run(), "--force"]


@case(
    "report_damaged_metrics",
    "msdata report on an output set whose metrics.parquet is damaged",
    2,
    ("metrics.parquet", "cannot read"),
)
def _report_damaged(work: Work) -> Prepared:
    p = work.out / "metrics.parquet"
    data = bytearray(p.read_bytes())
    data[len(data) // 2 : len(data) // 2 + 64] = b"\x00" * 64
    p.write_bytes(bytes(data[: len(data) - 200]))
    return ["report", str(work.out)]


@case(
    "lock_garbage",
    "OUT/.msdata-lock holds 300 bytes of binary garbage (no run holds it)",
    0,
    handled=True,
    outputs_unchanged=False,
)
def _lock_garbage(work: Work) -> Prepared:
    (work.out / ".msdata-lock").write_bytes(bytes(range(256)) + b"\xff\xfe" * 22)
    return work.run()


@case(
    "out_cache_is_a_file",
    "OUT/.cache replaced by a file",
    2,
    (".cache", "a file where msdata writes a folder"),
)
def _cache_file(work: Work) -> Prepared:
    shutil.rmtree(work.out / ".cache")
    (work.out / ".cache").write_text("not a folder", encoding="utf-8")
    return work.run()


# ====================================================================== running the battery
@dataclass
class Report:
    """How one case went: ``verdict`` is ``clear_error``, ``handled``, ``traceback``, ``silent`` or
    ``wrong`` (another mismatch); ``problems`` say what did not match."""

    name: str
    fault: str
    verdict: str
    code: int
    problems: list[str]
    output: str

    @property
    def passed(self) -> bool:
        return not self.problems


LOCK_FILES = (".msdata-lock",)


def _snapshots(work: Work) -> tuple[dict[str, str], dict[str, str]]:
    inputs = snapshot(work.session, skip=("msdata-out", *LOCK_FILES))
    outputs = snapshot(work.out, skip=LOCK_FILES) if work.out != work.session else inputs
    return inputs, outputs


def run_case(c: Case, root: Path, base: Base) -> Report:
    """Run one case in a fresh copy below ``root`` and judge it."""
    work = new_work(root, base)
    try:
        prepared = c.prepare(work)
        before_in, before_out = _snapshots(work)
        cwd = c.cwd(work) if c.cwd else None
        res = prepared() if callable(prepared) else invoke(prepared, cwd)
        after_in, after_out = _snapshots(work)
        problems = _judge(c, work, res, before_in != after_in, before_out != after_out)
    except Exception:
        res = Result(-1, "", traceback.format_exc())
        problems = ["the battery itself failed:\n" + res.traceback]
    finally:
        extra = work.notes.get("cleanup")
        if isinstance(extra, Path):
            shutil.rmtree(extra, ignore_errors=True)
    return Report(c.name, c.fault, _verdict(c, res, problems), res.code, problems, res.output[-3000:])


def _judge(c: Case, work: Work, res: Result, inputs_changed: bool, outputs_changed: bool) -> list[str]:
    problems = []
    if res.code != c.expect:
        problems.append(f"exit code {res.code}, expected {c.expect}")
    low = res.output.lower()
    problems += [f"the message lacks {k!r}" for k in c.keywords if k.lower() not in low]
    if res.traceback or "Traceback (most recent call last)" in res.output:
        problems.append("a traceback reached the user")
    if "np.float64(" in res.output:
        problems.append("np.float64(...) in the message")
    if inputs_changed:
        problems.append("an input file was changed")
    if c.outputs_unchanged and outputs_changed:
        problems.append("the earlier outputs were changed")
    if c.check is not None and not (res.traceback or (problems and res.code == -1)):
        problems += c.check(work, res)
    return problems


def _verdict(c: Case, res: Result, problems: list[str]) -> str:
    if res.traceback or "Traceback (most recent call last)" in res.output:
        return "traceback"
    if not problems:
        return "handled" if c.handled else "clear_error"
    if (res.code == 0 and c.expect != 0) or (c.handled and res.code in (0, 1)):
        return "silent"
    return "wrong"


def run_battery(root: Path, names: list[str] | None = None) -> list[Report]:
    """Every case (or those named) below ``root``, with the base session made once."""
    base = make_base(root / "base")
    chosen = [c for c in CASES if not names or c.name in names]
    return [run_case(c, root / c.name, base) for c in chosen]


def totals(reports: list[Report]) -> dict[str, object]:
    """The battery's totals (what the script prints)."""
    count = {
        v: sum(r.verdict == v for r in reports) for v in ("clear_error", "handled", "traceback", "silent")
    }
    return {
        "cases": len(reports),
        "passed": sum(r.passed for r in reports),
        "clear_errors": count["clear_error"],
        "handled": count["handled"],
        "tracebacks": count["traceback"],
        "silent_results": count["silent"],
        "failures": {r.name: r.problems for r in reports if not r.passed},
    }


@contextlib.contextmanager
def _folder(keep: str | None) -> Iterator[Path]:
    if keep:
        Path(keep).mkdir(parents=True, exist_ok=True)
        yield Path(keep)
    else:
        with tempfile.TemporaryDirectory(prefix="msdata-faults-") as d:
            yield Path(d)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--keep", help="work in this folder and keep it (default: a temporary folder)")
    ap.add_argument("--only", nargs="*", help="run only these cases")
    ap.add_argument("--list", action="store_true", help="list the cases and exit")
    args = ap.parse_args()
    if args.list:
        print(json.dumps({c.name: c.fault for c in CASES}, indent=2))
        return
    t0 = time.perf_counter()
    with _folder(args.keep) as root:
        reports = run_battery(root, args.only)
    print(json.dumps({**totals(reports), "seconds": round(time.perf_counter() - t0, 1)}, indent=2))


if __name__ == "__main__":
    main()
