from __future__ import annotations

from pathlib import Path

import pytest

from msdata.fileio import atomic_path, atomic_write_text


def test_atomic_write_replaces_and_leaves_no_temporary(tmp_path: Path) -> None:
    p = tmp_path / "out" / "a.txt"
    atomic_write_text(p, "one")
    atomic_write_text(p, "two")
    assert p.read_text() == "two"
    assert sorted(x.name for x in p.parent.iterdir()) == ["a.txt"]


def test_interrupted_write_keeps_old_file(tmp_path: Path) -> None:
    p = tmp_path / "a.txt"
    p.write_text("old")
    with pytest.raises(RuntimeError), atomic_path(p) as tmp:
        tmp.write_text("half")
        raise RuntimeError("killed")
    assert p.read_text() == "old"
    assert sorted(x.name for x in tmp_path.iterdir()) == ["a.txt"]


def test_process_parents_gives_each_process_its_parent() -> None:
    """``process_parents`` (Linux /proc): this process's parent is ``os.getppid()``, a child started
    here has this process as parent, and a child that has ended and was reaped is gone; ``pid_alive``
    reads the same files."""
    import os
    import subprocess
    import sys

    import pytest

    from msdata.fileio import pid_alive, process_parents

    if process_parents() is None:
        pytest.skip("no /proc on this system")
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        parents = process_parents()
        assert parents is not None
        assert parents[os.getpid()] == os.getppid()
        assert parents[child.pid] == os.getpid() and pid_alive(child.pid)
    finally:
        child.kill()
        child.wait()
    assert child.pid not in (process_parents() or {}) and not pid_alive(child.pid)
