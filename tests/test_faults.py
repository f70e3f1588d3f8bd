"""The fault battery (``pipelines/fault_battery.py``): every bad input and fault gives its exit code, a
message with the key words, and leaves the inputs and the earlier outputs as they were; plus the
mechanisms behind it (temporaries, the lock, value masks, clock repair, summary text) tested directly.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scripts import load_script, python_words

ROOT = Path(__file__).resolve().parents[1]


fb = load_script("fault_battery")


@pytest.fixture(scope="module")
def base(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    return fb.make_base(tmp_path_factory.mktemp("faults"))


def test_the_battery_has_every_case_of_the_issue() -> None:
    names = {c.name for c in fb.CASES}
    assert len(names) == len(fb.CASES) >= 30
    for prefix in ("cache_", "out_", "lock_", "signal_", "values_", "check_", "noarg_", "write_", "msg_"):
        assert any(n.startswith(prefix) for n in names), prefix


@pytest.mark.parametrize("case", fb.CASES, ids=[c.name for c in fb.CASES])
def test_fault(case, base, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    if case.name.startswith("signal_") and not Path("/proc/self/stat").exists():
        pytest.skip("process trees are read from /proc")
    report = fb.run_case(case, tmp_path, base)
    assert report.passed, f"{case.fault}: {report.problems}\n--- output ---\n{report.output}"
    assert report.verdict == ("handled" if case.handled else "clear_error")


def test_totals_count_verdicts() -> None:
    reports = [
        fb.Report("a", "f", "clear_error", 2, [], ""),
        fb.Report("b", "f", "silent", 0, ["no finding"], ""),
        fb.Report("c", "f", "traceback", 1, ["a traceback reached the user"], ""),
        fb.Report("d", "f", "handled", 0, [], ""),
    ]
    t = fb.totals(reports)
    assert (t["cases"], t["passed"], t["clear_errors"], t["handled"]) == (4, 2, 1, 1)
    assert (t["tracebacks"], t["silent_results"]) == (1, 1)
    assert set(t["failures"]) == {"b", "c"}


# ---------------------------------------------------------------------- the mechanisms, directly
def test_temporaries_are_named_apart_and_only_dead_runs_ones_are_cleaned(tmp_path: Path) -> None:
    """Issue 26, item 3: only temporaries the output folder's ledger lists with their random token,
    whose writer is gone, are deleted; user files named like temporaries (old pid pattern, or a token
    the ledger never recorded) stay, and so does a live process's temporary."""
    from msdata.fileio import LEDGER_NAME, MARKER, TEMP_PREFIX, atomic_path, clean_temporaries, is_temporary

    (tmp_path / MARKER).write_text("{}")
    killed = (
        "import os, sys\nfrom pathlib import Path\nfrom msdata.fileio import atomic_path\n"
        "cm = atomic_path(Path(sys.argv[1]) / 'sub' / 'drives.csv')\n"
        "print(cm.__enter__(), flush=True)\nos._exit(0)\n"
    )
    res = subprocess.run(
        [sys.executable, "-c", killed, str(tmp_path)], capture_output=True, text=True, check=True
    )
    dead = Path(res.stdout.strip())
    assert dead.is_file() and is_temporary(dead) and dead.parent == tmp_path / "sub"
    with atomic_path(tmp_path / "metrics.parquet") as tmp:
        assert (
            tmp.name.startswith(TEMP_PREFIX) and tmp.name.endswith("-metrics.parquet") and is_temporary(tmp)
        )
        tmp.write_text("x")
        user = [
            tmp_path / ".notes.tmp.txt",
            tmp_path / "a.tmp",
            tmp_path / ".msdata-tmp-notes.txt",
            tmp_path / ".msdata-tmp-4000000-thesis.tex",  # the old pid pattern, a dead pid
            tmp_path / "sub" / f"{TEMP_PREFIX}0123456789abcdef-draft.txt",  # a token never recorded
        ]
        for p in user:
            p.write_text("keep")
        assert clean_temporaries(tmp_path) == [dead]
        assert tmp.exists()  # this process is alive: its temporary stays
    assert all(p.read_text() == "keep" for p in user)
    assert (tmp_path / "metrics.parquet").read_text() == "x"
    entries = [json.loads(line) for line in (tmp_path / LEDGER_NAME).read_text().splitlines()]
    assert any(e["kind"] == "file" and e["path"] == "metrics.parquet" for e in entries)
    assert not any(e["path"] == f"sub/{dead.name}" for e in entries)  # cleaned: its entry dropped


def test_a_write_error_names_the_file(tmp_path: Path) -> None:
    from msdata.errors import OutputWriteError
    from msdata.fileio import atomic_path

    target = tmp_path / "metrics.csv"
    with pytest.raises(OutputWriteError, match=r"metrics\.csv.*No space left on device"), atomic_path(target):
        raise OSError(28, "No space left on device")
    assert not list(tmp_path.iterdir())


def test_the_lock_refuses_a_second_holder_and_takes_over_a_killed_ones(tmp_path: Path) -> None:
    from msdata.outdir import LOCK_NAME, OutputLock, OutputLockedError

    holder = fb.start_holder(tmp_path, 120)
    try:
        with pytest.raises(OutputLockedError, match=f"pid {holder.pid}"):
            OutputLock(tmp_path).acquire()
    finally:
        fb.stop(holder, signal.SIGKILL)
    assert (tmp_path / LOCK_NAME).is_file()  # a killed run leaves its lock file
    told: list[str] = []
    with OutputLock(tmp_path, notify=told.append) as lock:
        assert lock.stale is not None and lock.stale.pid == holder.pid
        assert any("took over" in m for m in told)
    assert not (tmp_path / LOCK_NAME).exists()  # released: the file is gone


def test_out_dir_rules(tmp_path: Path) -> None:
    from msdata.errors import ParameterError
    from msdata.outdir import MARKER, check_out_dir

    session = tmp_path / "s"
    (session / "raw").mkdir(parents=True)
    data = session / "raw" / "a.txt"
    data.write_text("x")
    kw = {"session_root": session, "inputs": [data]}
    for bad, words in (
        (session, "session folder"),
        (session / "raw", "holds input files"),
        (tmp_path, "holds"),
    ):
        with pytest.raises(ParameterError, match=words):
            check_out_dir(bad, **kw)  # type: ignore[arg-type]
        check_out_dir(bad, force=True, **kw)  # type: ignore[arg-type]
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "x.docx").write_text("x")
    with pytest.raises(ParameterError, match="not an msdata output"):
        check_out_dir(foreign, **kw)  # type: ignore[arg-type]
    (foreign / MARKER).write_text("{}")
    check_out_dir(foreign, **kw)  # type: ignore[arg-type]
    check_out_dir(tmp_path / "new", **kw)  # type: ignore[arg-type]
    bag = session / "raw" / "bag"  # a ROS 2 bag folder: every file in it is an input (was a KeyError)
    for force in (False, True):
        with pytest.raises(ParameterError, match=r"--out lies inside a recording folder.*ROS 2 bag"):
            check_out_dir(bag / "out", input_folders=[bag], force=force, **kw)  # type: ignore[arg-type]
    check_out_dir(tmp_path / "new", input_folders=[bag], **kw)  # type: ignore[arg-type]


def test_the_session_names_its_bag_folders(tmp_path: Path) -> None:
    from msdata.session import parse_manifest

    bag = tmp_path / "raw" / "bag"
    bag.mkdir(parents=True)
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    csv = tmp_path / "raw" / "head.csv"
    csv.write_text("t,yaw,pitch,roll\n0,0,0,0\n")
    manifest = {
        "session": {"name": "s"},
        "sensors": [
            {"id": "veh", "kind": "vehicle_imu", "format": "rosbag"},
            {
                "id": "ic3",
                "kind": "head_orientation",
                "format": "columns",
                "options": {"preset": "intersense"},
            },
        ],
        "participants": [{"id": "P1"}],
        "drives": [
            {
                "id": "d1",
                "condition": "mild",
                "runs": [1],
                "driver": "P1",
                "vehicle_imu": {"sensor": "veh", "file": str(bag)},
                "head_orientation": {"driver": {"sensor": "ic3", "file": str(csv)}},
            }
        ],
    }
    assert parse_manifest(manifest, tmp_path).input_folders() == [bag]


def test_impossible_values_are_masked_with_a_finding() -> None:
    from msdata.stream import build_stream

    n = 50
    acc = np.tile([0.0, 0.0, 9.81], (n, 1))
    acc[3, 0], acc[4, 1], acc[5] = 1e308, np.inf, [800.0, 800.0, 0.0]  # |acc| 1131 > 1000
    gyr = np.zeros((n, 3))
    gyr[7, 2] = -101.0
    s = build_stream(name="x", t_s=np.arange(n) * 0.01, acc=acc, gyr=gyr)
    assert np.isnan(s.acc[[3, 4, 5]]).all() and np.isfinite(s.acc[[2, 6]]).all()  # type: ignore[index]
    assert np.isnan(s.gyr[7]).all() and np.isfinite(s.gyr[8]).all()  # type: ignore[index]
    found = {(f.code, f.count) for f in s.findings}
    assert ("impossible_values", 3) in found and ("impossible_values", 1) in found


def test_clock_jump_repair_keeps_lost_packets_and_counter_wraps() -> None:
    from msdata.io.xsens import repair_clock_jumps

    counter = np.array([0, 1, 2, 4, 5, 6, 7])  # two packets lost after row 2 (row 3 is counter 4)
    ticks = np.array([0, 100, 200, 400, 500, 600 + 6_000_000, 700 + 6_000_000])
    fixed, msg = repair_clock_jumps(ticks, counter)
    assert fixed.tolist() == [0, 100, 200, 400, 500, 600, 700]
    assert msg is not None and msg[1] == 1 and "+600 s" in msg[0]
    # 65536 + 1 packets lost at once: the counter steps by 1 but the clock by 65537 packets
    ticks2 = np.array([0, 100, 100 + 65537 * 100, 100 + 65538 * 100])
    same, none = repair_clock_jumps(ticks2, np.array([0, 1, 2, 3]))
    assert none is None and same.tolist() == ticks2.tolist()


def test_summary_never_shows_a_drive_label_nan() -> None:
    from msdata.errors import Finding
    from msdata.runner import RunOutcome, _findings_table, summary_text

    rows = [Finding("critical", "no_runs", "no run could be analysed", source="statistics").to_dict()]
    findings = _findings_table(rows, Path("/"))
    out = RunOutcome(Path("o"), pd.DataFrame(), pd.DataFrame(), findings, pd.DataFrame())
    text = summary_text(out)
    assert "CRITICAL statistics: no run could be analysed" in text and "nan" not in text


def test_messages_never_show_numpy_reprs() -> None:
    from msdata.errors import Finding, describe

    assert "np." not in describe("x", found=f"{np.float64(1.5)!r} and {np.int64(3)!r}")
    assert Finding("info", "c", f"t = {np.float64(2.0)!r}").message == "t = 2.0"


def test_workers_ignore_ctrl_c_and_die_with_their_parent(tmp_path: Path) -> None:
    """``worker_init`` in a child whose parent is then killed: the child is gone at once."""
    if not sys.platform.startswith("linux"):
        pytest.skip("PR_SET_PDEATHSIG is Linux only")
    code = (
        "import os, subprocess, sys, time\n"
        "child = subprocess.Popen([sys.executable, '-c', "
        "'import os, time; from msdata._lifeline import worker_init; worker_init(os.getppid()); "
        "print(os.getpid(), flush=True); time.sleep(120)'], stdout=subprocess.PIPE, text=True)\n"
        "print(child.stdout.readline().strip(), flush=True)\n"
        "time.sleep(120)\n"
    )
    parent = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    child: int | None = None
    try:
        assert parent.stdout is not None
        child = int(parent.stdout.readline())
        os.kill(child, signal.SIGINT)  # ignored
        assert not fb.wait_for(lambda: not fb.alive({child}), 0.5)
        parent.kill()
        parent.wait(timeout=30)
        assert fb.wait_for(lambda: not fb.alive({child}), 10.0), "the child outlived its parent"
    finally:
        parent.kill()
        parent.wait()
        for p in fb.alive({child} if child else set()):
            os.kill(p, signal.SIGKILL)


def test_the_signal_cases_start_msdata_interruptible() -> None:
    """A process started with SIGINT ignored (the background of a script: CI, check-quickstart) passes
    that on, and Python then raises no KeyboardInterrupt: a Ctrl-C case would find the run going on to
    exit 0. The battery's trampoline gives the command the default disposition back."""
    probe = [
        sys.executable,
        "-c",
        "import signal; print(signal.getsignal(signal.SIGINT) is signal.default_int_handler)",
    ]
    for cmd, expected in ((probe, "False"), (fb.interruptible(probe), "True")):
        parent = (
            "import signal, subprocess, sys; signal.signal(signal.SIGINT, signal.SIG_IGN); "
            f"print(subprocess.run({cmd!r}, capture_output=True, text=True).stdout.strip())"
        )
        out = subprocess.run([sys.executable, "-c", parent], capture_output=True, text=True, check=True)
        assert out.stdout.strip() == expected, (cmd, out.stdout, out.stderr)


def test_an_interrupted_run_ends_even_when_a_thread_would_hold_the_exit() -> None:
    """A process pool whose worker was killed while it sent its result keeps its manager thread
    waiting for the rest of the message forever, and Python's exit waits for that thread: an
    interrupted run (seen under load in the SIGINT case) then never ended. Stood in for by a thread
    blocked for good: the interrupted run still says so and exits 130 at once; without such a thread
    it exits 130 the usual way."""
    code = (
        "import sys, threading\n"
        "if sys.argv[1] == 'stuck':\n"
        "    threading.Thread(target=threading.Event().wait, name='pool-manager').start()\n"
        "import typer\n"
        "from msdata.cli.run import _interrupted\n"
        "try:\n"
        "    _interrupted(KeyboardInterrupt(), None)\n"
        "except typer.Exit as e:\n"
        "    print('typer exit', e.exit_code)\n"
        "    sys.exit(e.exit_code)\n"
    )
    for how, said in (("stuck", ""), ("free", "typer exit 130")):
        res = subprocess.run(
            [sys.executable, "-c", code, how], capture_output=True, text=True, timeout=60, check=False
        )
        assert res.returncode == 130, (how, res.stdout, res.stderr)
        assert "interrupted (SIGINT)" in res.stderr and "nothing was written" in res.stderr
        assert res.stdout.strip() == said


def test_an_interrupted_pool_ends_even_when_a_result_was_cut_off() -> None:
    """The cause itself: a message cut off in the pool's results pipe (its header promises 1 MiB, ten
    bytes follow, as a worker killed while it sent leaves it). The pool's manager thread reads the
    header and waits for the rest. When the executor is left by an interrupt, it kills the workers
    and closes this process's write end of the pipe, so the thread reads EOF and ends at once, and the
    interpreter exits. Before, the thread waited forever, and so did the exit (the timeout)."""
    code = (
        "import os, struct, threading, time\n"
        "from msdata.runner._executor import Executor\n"
        "ex = Executor(jobs=2, reports=False)\n"
        "try:\n"
        "    with ex:\n"
        "        assert ex.result(ex.submit(os.getpid)) != os.getpid()\n"
        "        pool = ex._pool\n"
        "        manager = pool._executor_manager_thread\n"
        "        os.write(pool._result_queue._writer.fileno(), struct.pack('!i', 1 << 20) + b'x' * 10)\n"
        "        time.sleep(0.5)\n"
        "        t0 = time.perf_counter()\n"
        "        raise KeyboardInterrupt\n"
        "except KeyboardInterrupt:\n"
        "    took = time.perf_counter() - t0\n"
        "print(manager.is_alive(), round(took, 1) < 5, flush=True)\n"
    )
    assert python_words(code) == ["False", "True"]


def test_an_interrupted_pool_ends_even_with_a_worker_it_never_recorded(tmp_path: Path) -> None:
    """The second cause: an interrupt while the pool starts a worker leaves a child of the fork server
    that the pool never recorded. It holds the task pipe open without reading it (stood in for by a
    process that sleeps with the pool's task queue), so the pool's feeder stays blocked in a send of
    a large task (both workers busy), its manager thread waits for the feeder, and the exit waits for
    both. Left by an interrupt, the executor kills every child of the fork server: the thread ends at
    once. Before, it waited (10 s, then the exit forever: the timeout)."""
    (tmp_path / "holder.py").write_text("import time\n\n\ndef hold(queue):\n    time.sleep(600)\n")
    code = (
        "import multiprocessing as mp, os, time\n"
        "import holder\n"
        "from msdata.runner._executor import Executor\n"
        "ex = Executor(jobs=2, reports=False)\n"
        "try:\n"
        "    with ex:\n"
        "        pool = ex._pool\n"
        "        busy = [ex.submit(time.sleep, 60) for _ in range(2)]\n"
        "        ctx = mp.get_context('forkserver')\n"
        "        ctx.Process(target=holder.hold, args=(pool._call_queue,), daemon=True).start()\n"
        "        big = ex.submit(len, b'x' * (8 << 20))\n"
        "        time.sleep(1.0)\n"
        "        manager = pool._executor_manager_thread\n"
        "        t0 = time.perf_counter()\n"
        "        raise KeyboardInterrupt\n"
        "except KeyboardInterrupt:\n"
        "    took = time.perf_counter() - t0\n"
        "print(manager.is_alive(), round(took, 1) < 5, flush=True)\n"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), str(ROOT)])}
    assert python_words(code, env=env) == ["False", "True"]


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["sigint", "sigterm"])
def test_an_interrupted_report_says_so_and_leaves_whole_reports(sig: int, base, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    """``msdata report --jobs 2`` sent SIGINT (started as from a terminal) or SIGTERM while its workers
    draw: exit 128 + the signal with a sentence saying what is left and no traceback, no process of it
    left, every file in reports/ a whole PDF (no temporary), the tables as they were, and the folder's
    lock released."""
    import shutil
    import time

    from msdata.fileio import LEDGER_NAME
    from msdata.outdir import OutputLock

    out = tmp_path / "out"
    shutil.copytree(base.out, out)
    skip = (*fb.LOCK_FILES, LEDGER_NAME, "reports")  # the ledger lists the reports written
    tables = fb.snapshot(out, skip=skip)
    family: set[int] = set()

    def drawing(proc: subprocess.Popen[str]) -> None:
        assert fb.wait_for(lambda: bool(fb.workers_of(proc.pid)) or proc.poll() is not None, 180)
        time.sleep(0.5)  # the workers draw now
        family.update(fb.descendants(proc.pid))

    code, stderr = _interrupted_command(["report", str(out), "--jobs", "2"], sig, drawing)
    assert code == 128 + sig, stderr
    name = signal.Signals(sig).name
    assert f"msdata: interrupted ({name}): the reports stopped before they were all written" in stderr
    assert "Run the same command again" in stderr and "Traceback" not in stderr, stderr
    assert fb.wait_for(lambda: not fb.alive(family), 5.0), fb.alive(family)
    for pdf in (out / "reports").iterdir():
        data = pdf.read_bytes()
        assert pdf.suffix == ".pdf" and data.startswith(b"%PDF") and b"%%EOF" in data[-32:], pdf.name
    assert fb.snapshot(out, skip=skip) == tables
    with OutputLock(out):  # raises OutputLockedError while a lock is held
        pass


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["sigint", "sigterm"])
def test_an_interrupted_validation_says_so(sig: int) -> None:
    """``msdata validate`` (started as from a terminal) sent SIGINT or SIGTERM while it simulates:
    exit 128 + the signal, a sentence saying that nothing was written, no traceback. Before, SIGINT
    ended it with exit 130 and not a word, and SIGTERM ended it by the signal."""
    import time

    code, stderr = _interrupted_command(["validate"], sig, lambda _proc: time.sleep(3.0))  # it simulates
    assert code == 128 + sig, stderr
    name = signal.Signals(sig).name
    said = f"msdata: interrupted ({name}): the validation stopped before it finished; nothing was written."
    assert said in stderr and "Traceback" not in stderr, stderr


def _whole_file(path: Path) -> bool:
    """A CSV that pandas reads with at least one row, or a PNG from its signature to its IEND chunk."""
    data = path.read_bytes()
    if path.suffix == ".png":
        return data.startswith(b"\x89PNG\r\n\x1a\n") and data[-12:-4] == b"\x00\x00\x00\x00IEND"
    return path.suffix == ".csv" and len(pd.read_csv(path)) > 0


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["sigint", "sigterm"])
def test_a_validation_interrupted_while_it_writes_leaves_whole_files(sig: int, tmp_path: Path) -> None:
    """``msdata validate --out D`` sent SIGINT or SIGTERM once its first file is in D, while it writes
    the others: exit 128 + the signal, the sentence that each file written is whole, and so it is (every
    CSV reads, every PNG ends with its IEND chunk); no temporary is left in D and no process of it."""
    from msdata.fileio import is_temporary

    out = tmp_path / "validation"
    family: set[int] = set()

    def finals() -> list[Path]:
        return [p for p in out.iterdir() if not is_temporary(p.name)] if out.is_dir() else []

    def first_file(proc: subprocess.Popen[str]) -> None:
        assert fb.wait_for(lambda: bool(finals()) or proc.poll() is not None, 240.0), "nothing written"
        family.update(fb.descendants(proc.pid))

    code, stderr = _interrupted_command(["validate", "--out", str(out)], sig, first_file)
    assert code == 128 + sig, stderr
    name = signal.Signals(sig).name
    assert f"msdata: interrupted ({name}): the validation stopped before it finished" in stderr, stderr
    assert "is whole" in stderr and "Traceback" not in stderr, stderr
    written = sorted(out.iterdir())
    assert written and not [p.name for p in written if is_temporary(p.name)], [p.name for p in written]
    assert all(_whole_file(p) for p in written), [p.name for p in written]
    assert fb.wait_for(lambda: not fb.alive(family), 5.0), fb.alive(family)


def _interrupted_command(
    args: list[str], sig: int, until: Callable[[subprocess.Popen[str]], None]
) -> tuple[int, str]:
    """``msdata ARGS`` started as from a terminal (:func:`fb.interruptible`, ``CI`` set), sent ``sig``
    once ``until(process)`` returns (the command must still run then); its exit code and stderr."""
    cmd = fb.interruptible(fb.msdata_cmd(*args))
    env = {**os.environ, "CI": "true"}
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        until(proc)
        assert proc.poll() is None, f"msdata {args[0]} was done before it could be interrupted"
        os.kill(proc.pid, sig)
        _stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    return proc.returncode, stderr


def test_the_docs_give_the_battery_its_size() -> None:
    """README and docs/session.md say how many cases the battery tries: that number is len(CASES)."""
    import re

    for doc in (ROOT / "README.md", ROOT / "docs" / "session.md"):
        said = re.findall(
            r"fault_battery\.py` tries (\d+) bad inputs", " ".join(doc.read_text(encoding="utf-8").split())
        )
        assert said == [str(len(fb.CASES))], (doc.name, said)
