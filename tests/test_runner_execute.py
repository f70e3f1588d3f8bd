"""The runner's task loop (:func:`msdata.runner._run._execute`) with a stand-in executor: the order in
which tasks are submitted, results handed on and the ``meanwhile`` work done (issue "Fast and
legible": the cached drives' signals are written while the first tasks run, not before they start)."""

from __future__ import annotations

import time
from concurrent.futures import Future
from pathlib import Path
from typing import Any

from msdata.runner._executor import _Progress
from msdata.runner._run import _execute, _Task


class _Recording:
    """An executor whose tasks finish at once, recording every call in ``events``."""

    in_flight = 2

    def __init__(self) -> None:
        self.events: list[str] = []

    def submit(self, fn: Any, *args: Any) -> Future[Any]:
        self.events.append(f"submit {args[0]}")
        fut: Future[Any] = Future()
        fut.set_result(fn(*args))
        return fut

    def wait_first(self, futures: Any) -> list[Any]:
        return [f for f in futures if f.done()][:1]

    @staticmethod
    def result(fut: Any) -> Any:
        return fut.result()

    @staticmethod
    def worker_died(result: Any) -> bool:
        return False


def _run(n: int) -> list[str]:
    ex = _Recording()
    tasks = [_Task("drive", f"d{i}", lambda k: k.upper(), (f"d{i}",)) for i in range(n)]
    bar = _Progress("off", n, n, time.perf_counter())
    _execute(
        ex,  # type: ignore[arg-type]
        tasks,
        bar,
        lambda task, res: ex.events.append(f"finished {task.key} {res}"),
        meanwhile=lambda: ex.events.append("meanwhile"),
    )
    return ex.events


def test_meanwhile_runs_once_after_the_first_submissions_and_before_any_result() -> None:
    events = _run(3)
    assert events.count("meanwhile") == 1
    i = events.index("meanwhile")
    assert events[:i] == ["submit d0", "submit d1"]  # the first in_flight tasks are already running
    assert all(not e.startswith("finished") for e in events[:i])
    assert [e for e in events if e.startswith("finished")] == [
        "finished d0 D0",
        "finished d1 D1",
        "finished d2 D2",
    ]


def test_no_task_runs_no_meanwhile_in_the_loop() -> None:
    # with nothing to run, the loop does not start: the caller does the work itself
    # (execute_drives writes the cached drives' signals then)
    assert _run(0) == []


def test_the_table_writers_hash_the_bytes_they_write(tmp_path: Path) -> None:
    """The provenance's output hashes come from the writers (no file read back): each digest is the
    SHA-256 of the file as it is on disk (hashlib over the bytes read here), the files read back as
    written, and a file written twice keeps the digest of its last write."""
    import hashlib

    import numpy as np
    import pandas as pd

    from msdata.runner._gather import DriveOutcomes, write_table_files
    from msdata.schema import OutputLayout

    layout = OutputLayout(tmp_path)
    df = pd.DataFrame({"a": [0.1, 2.0 / 3.0, np.nan], "b": ["x", "y", "z"]})
    done = DriveOutcomes(results={})
    done.wrote(write_table_files(layout, df, "t"))
    done.wrote(write_table_files(layout, df.iloc[:1], "t", parquet=False))
    csv, parquet = layout.table("t"), layout.table("t", ".parquet")
    assert done.written == [csv, parquet, csv]
    assert done.sha256 == {p: hashlib.sha256(p.read_bytes()).hexdigest() for p in (csv, parquet)}
    pd.testing.assert_frame_equal(pd.read_parquet(parquet), df)
    pd.testing.assert_frame_equal(pd.read_csv(csv), df.iloc[:1])


def test_follow_ups_are_queued_as_they_become_ready_and_not_counted_as_drives() -> None:
    """``more`` (the follow-ups: exposures, personal models) is asked after ``meanwhile`` and after every
    result; what it gives runs before the tasks still queued, and the progress counts only drives."""
    ex = _Recording()
    tasks = [_Task("drive", f"d{i}", lambda k: k.upper(), (f"d{i}",)) for i in range(3)]
    bar = _Progress("off", 3, 3, time.perf_counter())
    ready = {"d0": [_Task("exposure", "e0", lambda k: k * 2, ("e0",))]}
    finished: list[str] = []

    def more() -> list[_Task]:
        return ready.pop(finished[-1], []) if finished else []

    again = _execute(
        ex,  # type: ignore[arg-type]
        tasks,
        bar,
        lambda task, res: (finished.append(task.key), ex.events.append(f"finished {task.key} {res}")),
        more=more,
    )
    assert again == []
    assert [e for e in ex.events if e.startswith("finished")] == [
        "finished d0 D0",
        "finished d1 D1",
        "finished e0 e0e0",
        "finished d2 D2",
    ]
    assert ex.events.index("submit d1") < ex.events.index("submit e0") < ex.events.index("submit d2")
    assert bar.done == 3 and bar.drives_left == 0


def test_a_follow_up_whose_worker_died_is_handed_on_not_retried() -> None:
    """A follow-up is only a head start (the gathering computes what it lacks): a follow-up task whose
    worker died is not run again and gives no ``worker_died`` finding (not in the returned tasks)."""

    class _Dying(_Recording):
        @staticmethod
        def worker_died(result: Any) -> bool:
            return result == "died"

    ex = _Dying()
    tasks = [_Task("fit", "P01", lambda k: "died", ("P01",))]
    got: list[tuple[str, Any]] = []
    again = _execute(
        ex,  # type: ignore[arg-type]
        tasks,
        _Progress("off", 0, 0, time.perf_counter()),
        lambda task, res: got.append((task.key, res)),
    )
    assert again == [] and got == [("P01", "died")] and ex.events == ["submit P01"]


def test_signal_files_encoded_by_the_task_are_the_bytes_written_here(tmp_path: Path) -> None:
    """The drive's task encodes its signal files (``encode_signals``, in the worker) from the frames it
    made; the main process writes those bytes: the same files, byte for byte, as encoding the frames
    that travelled back (pickled) here, and a signal the task did not encode is encoded here."""
    import hashlib
    import pickle
    from types import SimpleNamespace

    import numpy as np
    import pandas as pd

    from msdata.runner._encode import encode_signals
    from msdata.runner._gather import write_signals
    from msdata.schema import OutputLayout

    t = np.arange(50) * 0.01
    sig = pd.DataFrame({"t_s": t, "acc_lat_m_s2": np.sin(t) / 3.0, "phase": ["motion"] * t.size})
    res = SimpleNamespace(
        signals={(1, "driver"): sig, (2, "passenger"): sig.iloc[::2]}, drive_signals={"driver": sig * 1}
    )
    encoded = encode_signals(res)  # type: ignore[arg-type]
    assert set(encoded) == {("run", 1, "driver"), ("run", 2, "passenger"), ("drive", "driver")}
    back = pickle.loads(pickle.dumps(res))
    here = write_signals(OutputLayout(tmp_path / "here"), "D1", back)
    del encoded[("run", 2, "passenger")]
    there = write_signals(OutputLayout(tmp_path / "there"), "D1", back, encoded)
    assert len(here) == len(there) == 3
    for (a, ha), (b, hb) in zip(here.items(), there.items(), strict=True):
        assert a.relative_to(tmp_path / "here") == b.relative_to(tmp_path / "there")
        assert a.read_bytes() == b.read_bytes() and ha == hb == hashlib.sha256(b.read_bytes()).hexdigest()


def test_the_workers_fork_server_can_start_before_the_executor() -> None:
    """``prestart_workers`` starts the fork server (Linux, more than one job, no scheduler) so that it
    imports while the main process plans; the executor entered later uses that server (the worker's
    parent), and ``--jobs 1`` or a scheduler start none."""
    import sys

    import pytest
    from scripts import python_words

    if not sys.platform.startswith("linux"):
        pytest.skip("the fork server is used on Linux only")
    code = (
        "import os, sys\n"
        "from multiprocessing import forkserver\n"
        "from msdata.fileio import process_parents\n"
        "from msdata.runner import Executor, prestart_workers\n"
        "def server():\n"
        "    return getattr(forkserver._forkserver, '_forkserver_pid', None)\n"
        "prestart_workers(1)\n"
        "prestart_workers(2, scheduler='tcp://nowhere:8786')\n"
        "print(server() is None)\n"
        "prestart_workers(2, reports=False)\n"
        "early = server()\n"
        "with Executor(2, reports=False) as ex:\n"
        "    worker = ex.result(ex.submit(os.getpid))\n"
        "    parent = process_parents()[worker]\n"
        "print(early is not None, server() == early, parent == early)\n"
    )
    assert python_words(code, timeout_s=120) == ["True", "True", "True", "True"]
