"""The output folder of ``msdata run``: which folders may be written, the marker, and the lock.

Rules (``README.md``, "What you get from msdata run"):

- msdata writes only into a folder that is empty, new, or already an msdata output (it holds the marker
  :data:`MARKER`, or a ``provenance.json`` of an earlier msdata version). The session folder, a folder
  holding input files and any other non-empty folder are refused (:func:`check_out_dir`) unless the
  user forces it.
- One run at a time writes into a folder: :class:`OutputLock` holds an exclusive lock on
  ``<out>/.msdata-lock`` (``flock``, released by the kernel when the process ends however it ends). A
  second run is refused at once or waits; a lock file left by a run that was killed is taken over.
- msdata deletes only what its ledger says it made (:func:`msdata.fileio.clean_temporaries`,
  :func:`msdata.fileio.made_by_msdata`), and never
  writes through a symbolic link to a folder outside the output folder (:func:`refuse_escaping_links`).

Orchestration only: no science here.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import os
import platform
import sys
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from msdata.errors import MsdataError, ParameterError, describe
from msdata.fileio import MARKER, atomic_write_text, write_error

if TYPE_CHECKING:
    from msdata.schema import OutputLayout

__all__ = [
    "LOCK_NAME",
    "MARKER",
    "LockHolder",
    "OutputLock",
    "OutputLockedError",
    "check_folders",
    "check_out_dir",
    "is_msdata_output",
    "mark_output",
    "refuse_escaping_links",
]

LOCK_NAME = ".msdata-lock"
"""The lock file of an output folder (JSON: pid, host, start time, command of the holder)."""


class OutputLockedError(ParameterError):
    """Another msdata run is writing into the output folder (``msdata run`` exits 2)."""


def is_msdata_output(folder: Path) -> bool:
    """Whether ``folder`` is an msdata output folder (the marker, or an earlier version's
    ``provenance.json``)."""
    if (folder / MARKER).is_file():
        return True
    prov = folder / "provenance.json"
    if not prov.is_file():
        return False
    try:
        return "msdata_version" in json.loads(prov.read_text(encoding="utf-8"))
    except (OSError, ValueError, TypeError):
        return False


def _inside(path: Path, folder: Path) -> bool:
    return path == folder or path.is_relative_to(folder)


def check_out_dir(
    out: Path,
    *,
    session_root: Path,
    inputs: Iterable[Path],
    force: bool = False,
    input_folders: Iterable[Path] = (),
) -> None:
    """Refuse an output folder msdata must not write into (before anything is written).

    Raises
    ------
    ParameterError
        ``out`` is a file or lies inside a recording that is a folder (a ROS 2 bag: its files are
        inputs); or (unless ``force``) it is the session folder, holds input files, or is a non-empty
        folder that is not an msdata output.
    """
    target = out.expanduser().resolve()
    if target.exists() and not target.is_dir():
        raise ParameterError(describe("--out is not a folder", file=out, expected="a folder", found="a file"))
    inside = [f for f in input_folders if _inside(target, Path(f).resolve())]
    if inside:
        raise ParameterError(
            describe(
                "--out lies inside a recording folder",
                file=out,
                expected="a folder outside the session's recordings",
                found=f"inside the ROS 2 bag {inside[0]}, whose files msdata reads",
                fix="choose an --out outside it (--force does not allow this)",
            )
        )
    if not force:
        _refuse_without_force(out, target, session_root=session_root, inputs=inputs)


def _refuse_without_force(out: Path, target: Path, *, session_root: Path, inputs: Iterable[Path]) -> None:
    """The refusals of :func:`check_out_dir` that ``--force`` lifts (``target``: ``out`` resolved): the
    session folder, a folder holding input files, a non-empty folder that is not an msdata output."""
    fix = "choose a new or empty folder (or pass --force to write there anyway)"
    if target == session_root.resolve():
        raise ParameterError(
            describe(
                "--out is the session folder",
                file=out,
                expected="a folder of its own for the outputs",
                found="the folder holding session.toml and the recordings",
                fix=fix,
            )
        )
    held = sorted(p for p in inputs if _inside(p.resolve(), target))
    if held:
        raise ParameterError(
            describe(
                "--out holds input files of the session",
                file=out,
                expected="a folder without recordings",
                found=f"{len(held)} input file(s) inside it, e.g. {held[0]}",
                fix=fix,
            )
        )
    if target.is_dir() and not is_msdata_output(target) and any(target.iterdir()):
        entries = sorted(p.name for p in target.iterdir())
        shown = ", ".join(entries[:5]) + (", ..." if len(entries) > 5 else "")
        raise ParameterError(
            describe(
                "--out is a non-empty folder that is not an msdata output",
                file=out,
                expected="a new or empty folder, or the output folder of an earlier msdata run",
                found=f"{len(entries)} entries: {shown}",
                fix=fix,
            )
        )


def refuse_escaping_links(out: Path) -> None:
    """Refuse an output folder holding a symbolic link to a folder outside it (msdata would write
    through it, e.g. ``OUT/signals -> /home/user``). Links to files are harmless: an output replaces
    the link itself, never its target.

    Raises
    ------
    ParameterError
        Naming the first such link and its target.
    """
    root = out.expanduser().resolve()
    if not root.is_dir():
        return
    for here, dirs, _files in os.walk(root, followlinks=False):
        for name in sorted(dirs):
            link = Path(here) / name
            if not link.is_symlink():
                continue
            target = link.resolve()
            if not _inside(target, root):
                raise ParameterError(
                    describe(
                        "the output folder holds a symbolic link to a folder outside it",
                        file=link,
                        expected="folders msdata made (it writes into them)",
                        found=f"a link to {target}",
                        fix="remove the link (msdata recreates the folder) or choose another --out",
                    )
                )


def check_folders(layout: OutputLayout) -> None:
    """Refuse an output folder where a folder msdata writes into is a file (or a file it writes is a
    folder), before anything is written: the earlier outputs stay as they were."""
    wrong = [(p, "a file", "a folder") for p in layout.folders if p.exists() and not p.is_dir()]
    wrong += [(p, "a folder", "a file") for p in (layout.provenance,) if p.is_dir()]
    if wrong:
        path, found, expected = wrong[0]
        raise ParameterError(
            describe(
                f"the output folder holds {found} where msdata writes {expected}",
                file=path,
                expected=f"{expected} (or nothing: msdata creates it)",
                found=found,
                fix="move it away, or choose another --out; nothing was written",
            )
        )


def mark_output(out: Path, version: str) -> None:
    """Write the marker :data:`MARKER` (once) so that later runs recognise the folder."""
    if not (out / MARKER).is_file():
        stamp = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
        atomic_write_text(out / MARKER, json.dumps({"msdata": version, "created": stamp}) + "\n")


@dataclass(frozen=True)
class LockHolder:
    """Who holds (or held) an output folder's lock."""

    pid: int | None
    host: str
    started: str
    command: str

    @classmethod
    def from_text(cls, text: str) -> LockHolder | None:
        """The holder written in a lock file, ``None`` for an empty or unreadable one."""
        try:
            d = json.loads(text)
            return cls(
                int(d["pid"]), str(d.get("host", "")), str(d.get("started", "")), str(d.get("command", ""))
            )
        except (ValueError, TypeError, KeyError):
            return None

    def describe(self) -> str:
        """``pid 123 on host x, started 2024-01-01T10:00:00+00:00 (msdata run ...)``."""
        cmd = f" ({self.command})" if self.command else ""
        return f"pid {self.pid} on host {self.host or '?'}, started {self.started or '?'}{cmd}"


def _me(command: str) -> dict[str, Any]:
    return {
        "pid": os.getpid(),
        "host": platform.node(),
        "started": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "command": command,
    }


class OutputLock:
    """An exclusive lock on an output folder, for the duration of a ``with`` block.

    Parameters
    ----------
    out
        The output folder (created when missing).
    wait
        Wait for another run to finish instead of raising :class:`OutputLockedError`.
    command
        The command line, recorded in the lock file for the message another run shows.
    notify
        Called with a sentence when waiting starts and when a stale lock is taken over.
    poll_s
        How often to try again while waiting, s.

    Attributes
    ----------
    stale
        The holder of a lock file that a run which ended without releasing it (killed) left behind,
        taken over by this lock; ``None`` otherwise.
    """

    def __init__(
        self,
        out: Path,
        *,
        wait: bool = False,
        command: str = "",
        notify: Callable[[str], None] | None = None,
        poll_s: float = 0.2,
    ) -> None:
        self.path = Path(out) / LOCK_NAME
        self.wait = wait
        self.command = command
        self.notify = notify or (lambda _msg: None)
        self.poll_s = poll_s
        self.stale: LockHolder | None = None
        self._fd: int | None = None

    def __enter__(self) -> OutputLock:
        self.acquire()
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()

    def _holder(self) -> LockHolder | None:
        try:
            return LockHolder.from_text(self.path.read_text(encoding="utf-8", errors="replace"))
        except OSError:
            return None

    def acquire(self) -> None:
        """Take the lock (waiting when ``wait``); raises :class:`OutputLockedError` otherwise."""
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise write_error(self.path.parent, err) from err
        told = False
        while True:
            fd = self._try_lock()
            if fd is not None:
                break
            holder = self._holder()
            who = holder.describe() if holder else "another process"
            if not self.wait:
                raise OutputLockedError(
                    describe(
                        "the output folder is in use by another msdata run",
                        file=self.path.parent,
                        expected="no other run writing into it",
                        found=f"the lock {self.path.name} held by {who}",
                        fix="wait for that run to finish (or pass --wait to wait for it), or choose "
                        "another --out",
                    )
                )
            if not told:
                self.notify(f"waiting for the run holding {self.path.parent} to finish ({who})")
                told = True
            time.sleep(self.poll_s)
        self._fd = fd
        try:
            with os.fdopen(os.dup(fd), "r+", encoding="utf-8", errors="replace") as fh:
                previous = fh.read()
                fh.seek(0)
                fh.truncate()
                fh.write(json.dumps(_me(self.command)) + "\n")
                fh.flush()
                os.fsync(fh.fileno())
        except OSError as err:
            self.release()
            raise write_error(self.path, err) from err
        holder = LockHolder.from_text(previous) if previous.strip() else None
        if holder is not None and holder.pid != os.getpid():
            self.stale = holder
            self.notify(
                f"took over the lock left by an earlier run that did not finish ({holder.describe()}); "
                "its drives that finished are reused"
            )

    def _try_lock(self) -> int | None:
        """A descriptor of the lock file with the lock held, or ``None`` when another process holds it."""
        while True:
            try:
                # never through a symbolic link: a link planted at OUT/.msdata-lock would make the lock
                # overwrite its target (O_NOFOLLOW: the open fails with ELOOP instead)
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0), 0o644)
            except OSError as err:
                raise write_error(self.path, err) from err
            if not _lock_fd(fd, self.path):
                os.close(fd)
                return None
            # the holder may have removed the file between our open and our lock: lock the file at the path
            try:
                same = os.path.samestat(os.fstat(fd), self.path.stat())
            except FileNotFoundError:
                same = False
            if same:
                return fd
            os.close(fd)

    def release(self) -> None:
        """Remove the lock file and release the lock (idempotent)."""
        if self._fd is None:
            return
        with contextlib.suppress(OSError):
            self.path.unlink()
        with contextlib.suppress(OSError):
            os.close(self._fd)
        self._fd = None


def _lock_fd(fd: int, path: Path) -> bool:
    """Try to lock ``fd`` exclusively without waiting; the lock ends with the process."""
    if sys.platform == "win32":
        import msvcrt

        try:
            msvcrt.locking(fd, msvcrt.LK_NBLCK, 1)
        except OSError:
            return False
        return True
    import fcntl

    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    except OSError as err:
        raise MsdataError(describe("cannot lock the output folder", file=path, found=str(err))) from err
    return True
