"""Atomic output files, and the ledger of what msdata made in an output folder.

An interrupted run never leaves a half-written output: a file is written to a temporary name in the
same folder, then renamed, so either the old file (or none) or the complete new one exists. A
temporary is named ``.msdata-tmp-<token>-<final name>`` (:data:`TEMP_PREFIX`, ``token`` 16 random hex
digits). Inside an msdata output folder (one holding :data:`MARKER`) every temporary and every file
written is recorded at creation in the folder's ledger (:data:`LEDGER_NAME`, one JSON line each:
kind, path relative to the folder, token, process id). Cleaning up (:func:`clean_temporaries`) deletes
only temporaries the ledger lists with their token, whose writer is gone; replacing outputs
(:func:`made_by_msdata`) touches only files the ledger lists. A user file is never deleted, whatever
its name. A write that fails (disk full, no permission, file too large) raises
:class:`msdata.errors.OutputWriteError` naming the file.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import re
import secrets
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO, Any

from msdata.errors import OutputWriteError, describe

__all__ = [
    "LEDGER_NAME",
    "MARKER",
    "TEMP_PREFIX",
    "atomic_path",
    "atomic_write_bytes",
    "atomic_write_text",
    "clean_temporaries",
    "is_temporary",
    "made_by_msdata",
    "pid_alive",
    "process_parents",
    "write_error",
]

TEMP_PREFIX = ".msdata-tmp-"
"""Prefix of every temporary file msdata writes (followed by its random token)."""
MARKER = ".msdata-output"
"""File that marks a folder as an msdata output folder (JSON: msdata version, creation time)."""
LEDGER_NAME = ".msdata-ledger"
"""The ledger of an output folder: what msdata created in it (JSON lines, appended)."""

_TEMP_RE = re.compile(r"^\.msdata-tmp-([0-9a-f]{16})-")


def write_error(path: str | os.PathLike[str], err: OSError) -> OutputWriteError:
    """The :class:`OutputWriteError` for ``err`` while writing ``path`` (the reason in words)."""
    reason = err.strerror or str(err) or type(err).__name__
    code = errno.errorcode.get(err.errno, "") if isinstance(err.errno, int) else ""
    fixes = {
        errno.ENOSPC: "free disk space or choose another --out, then run again (finished drives are cached)",
        errno.EDQUOT: "free space within your quota or choose another --out",
        errno.EFBIG: "the file system or a limit (ulimit -f) refuses files this large: choose another --out",
        errno.EACCES: "choose an --out folder you may write to",
        errno.EPERM: "choose an --out folder you may write to",
        errno.EROFS: "the file system is read-only: choose another --out",
    }
    return OutputWriteError(
        describe(
            "cannot write the output file",
            file=path,
            found=f"{reason}" + (f" ({code})" if code else ""),
            fix=fixes.get(err.errno or 0, "check the folder, then run again"),
        ),
        path,
    )


def is_temporary(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` is named like one of msdata's temporaries (``.msdata-tmp-<16 hex>-...``);
    only the ledger says whether msdata made it.

    >>> is_temporary(".msdata-tmp-0123456789abcdef-metrics.csv"), is_temporary(".msdata-tmp-4000000-a.tex")
    (True, False)
    """
    return _TEMP_RE.match(Path(path).name) is not None


def _stat_fields(stat: Path) -> list[str] | None:
    """The fields of a ``/proc/<pid>/stat`` file after the command name (state, parent pid, ...); None
    when the process is gone or the file unreadable (the command name, in parentheses, may hold spaces
    and parentheses itself: the fields start after the last ``)``)."""
    try:
        fields = stat.read_text().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return None
    return fields if len(fields) >= 2 else None


def process_parents() -> dict[int, int] | None:
    """Every process of this machine with its parent's id (Linux ``/proc``); None without ``/proc``."""
    proc = Path("/proc")
    if not (proc / "self" / "stat").exists():
        return None
    parents = {}
    for entry in proc.iterdir():
        if entry.name.isdigit():
            fields = _stat_fields(entry / "stat")
            if fields is not None and fields[1].isdigit():
                parents[int(entry.name)] = int(fields[1])
    return parents


def pid_alive(pid: int) -> bool:
    """Whether a process with this id exists on this machine (a zombie counts as gone)."""
    if pid <= 0:
        return False
    if Path("/proc/self/stat").exists():
        fields = _stat_fields(Path(f"/proc/{pid}/stat"))
        return fields is not None and fields[0] not in ("Z", "X")
    try:
        os.kill(pid, 0)
    except PermissionError:
        return True
    except OSError:
        return False
    return True


# ---------------------------------------------------------------------------------------- ledger
def _absolute(path: str | os.PathLike[str]) -> Path:
    """``path`` made absolute and normalised as text (symbolic links not followed)."""
    return Path(os.path.normpath(Path(path).absolute()))


def _output_root(path: Path) -> Path | None:
    """The msdata output folder holding ``path`` (the nearest folder above it with :data:`MARKER`)."""
    for folder in (path.parent, *path.parent.parents):
        if (folder / MARKER).is_file():
            return folder
    return None


def _record(root: Path, kind: str, path: Path, token: str = "") -> None:
    """Append one entry to ``root``'s ledger (``O_APPEND``: lines of concurrent writers stay whole; the
    ledger is never followed through a symbolic link). A ledger that cannot be written only means
    that msdata will not delete the file later."""
    line = json.dumps(
        {"kind": kind, "path": path.relative_to(root).as_posix(), "token": token, "pid": os.getpid()}
    )
    flags = os.O_WRONLY | os.O_APPEND | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0)
    with contextlib.suppress(OSError, ValueError):
        fd = os.open(root / LEDGER_NAME, flags, 0o644)
        try:
            os.write(fd, (line + "\n").encode())
        finally:
            os.close(fd)


def _entries(root: Path) -> list[dict[str, Any]]:
    """The ledger's entries (lines that are not valid entries are ignored)."""
    try:
        text = (root / LEDGER_NAME).read_text(encoding="utf-8", errors="replace")
    except OSError:
        return []
    out = []
    for line in text.splitlines():
        with contextlib.suppress(ValueError):
            e = json.loads(line)
            if isinstance(e, dict) and isinstance(e.get("path"), str) and isinstance(e.get("pid"), int):
                out.append(e)
    return out


def _listed(root: Path, e: dict[str, Any]) -> Path | None:
    """The entry's file, when its path stays inside ``root`` (a tampered ledger cannot point out)."""
    p = Path(os.path.normpath(root / e["path"]))
    return p if p.is_relative_to(root) and p != root else None


def made_by_msdata(path: str | os.PathLike[str]) -> bool:
    """Whether the ledger of the output folder holding ``path`` lists it as a file msdata wrote."""
    p = _absolute(path)
    root = _output_root(p)
    if root is None:
        return False
    return any(e.get("kind") == "file" and _listed(root, e) == p for e in _entries(root))


def clean_temporaries(root: str | os.PathLike[str]) -> list[Path]:
    """Delete the temporaries that runs which no longer exist left in the output folder ``root``;
    returns them.

    Only files the ledger lists as temporaries, named with their recorded token, whose writing process
    is gone, are deleted: a live process's temporaries and every other file (whatever its name) stay.
    The ledger is then rewritten without the entries of files that no longer exist.
    """
    base = _absolute(root)
    removed: list[Path] = []
    if not (base / LEDGER_NAME).is_file() or (base / LEDGER_NAME).is_symlink():
        return removed
    keep: dict[tuple[str, str], str] = {}  # the last entry of each file that still exists
    for e in _entries(base):
        p = _listed(base, e)
        if p is None:
            continue
        if e.get("kind") == "tmp":
            ours = _TEMP_RE.match(p.name) is not None and p.name.startswith(f"{TEMP_PREFIX}{e.get('token')}-")
            if ours and p.is_file() and not p.is_symlink() and not pid_alive(int(e["pid"])):
                with contextlib.suppress(OSError):
                    p.unlink()
                    removed.append(p)
        if p.exists():
            keep[(str(e.get("kind")), str(p))] = json.dumps(e)
    with contextlib.suppress(OSError):
        atomic_write_text(base / LEDGER_NAME, "".join(f"{line}\n" for line in keep.values()))
    return removed


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str], suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success rename it onto ``path``, else delete it.

    Use it for writers that want a file name (``df.to_parquet(tmp)``, ``fig.savefig(tmp)``). The
    temporary name (``.msdata-tmp-<token>-<name>``) ends like the final name (or with ``suffix``) so
    that libraries choosing a format by suffix behave the same. Inside an output folder the temporary
    and then the file are recorded in its ledger. An ``OSError`` while writing becomes
    :class:`~msdata.errors.OutputWriteError` naming ``path``.
    """
    final = _absolute(path)
    sfx = final.suffix if suffix is None else suffix
    stem = final.name[: len(final.name) - len(final.suffix)] if final.suffix else final.name
    token = secrets.token_hex(8)
    tmp = final.parent / f"{TEMP_PREFIX}{token}-{stem}{sfx}"
    try:
        final.parent.mkdir(parents=True, exist_ok=True)
        root = _output_root(final) if final.name != LEDGER_NAME else None
        if root is not None:
            _record(root, "tmp", tmp, token)
        os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0), 0o600))
    except OSError as err:
        raise write_error(final, err) from err
    try:
        yield tmp
        # the temporary is created 0600; outputs get the usual permissions (0666 minus the umask)
        umask = os.umask(0)
        os.umask(umask)
        with contextlib.suppress(FileNotFoundError):
            tmp.chmod(0o666 & ~umask)
        tmp.replace(final)
        if root is not None:
            _record(root, "file", final)
    except OSError as err:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise write_error(final, err) from err
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def _write(path: str | os.PathLike[str], mode: str, writer: Callable[[IO[Any]], object], **kw: Any) -> Path:
    with atomic_path(path) as tmp, tmp.open(mode, **kw) as fh:
        writer(fh)
        fh.flush()
        os.fsync(fh.fileno())
    return Path(path)


def atomic_write_text(path: str | os.PathLike[str], text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically; returns the path."""
    return _write(path, "w", lambda fh: fh.write(text), encoding=encoding, newline="")


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; returns the path."""
    return _write(path, "wb", lambda fh: fh.write(data))
