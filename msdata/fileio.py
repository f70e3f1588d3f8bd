"""Atomic output files: write to a temporary name in the same folder, then rename.

An interrupted run therefore never leaves a half-written output: either the old file (or none) or
the complete new one exists. The temporaries are named ``.msdata-tmp-<pid>-<random>-<final name>``
(:data:`TEMP_PREFIX`), a name no user file has, so that cleaning up after a killed run
(:func:`clean_temporaries`) can never delete anything msdata did not create. A write that fails (disk
full, no permission, file too large) raises :class:`msdata.errors.OutputWriteError` naming the file.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO, Any

from msdata.errors import OutputWriteError, describe

__all__ = [
    "TEMP_PREFIX",
    "atomic_path",
    "atomic_write_bytes",
    "atomic_write_text",
    "clean_temporaries",
    "is_temporary",
    "pid_alive",
    "write_error",
]

TEMP_PREFIX = ".msdata-tmp-"
"""Prefix of every temporary file msdata writes (followed by the writing process id)."""

_TEMP_RE = re.compile(r"^\.msdata-tmp-(\d+)-")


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
    """Whether ``path`` is named like one of msdata's temporaries (``.msdata-tmp-<pid>-...``).

    >>> is_temporary(".msdata-tmp-123-abc-metrics.csv"), is_temporary(".notes.tmp.txt")
    (True, False)
    """
    return _TEMP_RE.match(Path(path).name) is not None


def pid_alive(pid: int) -> bool:
    """Whether a process with this id exists on this machine (a zombie counts as gone)."""
    if pid <= 0:
        return False
    if Path("/proc/self/stat").exists():
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except (OSError, IndexError):
            return False
        return state not in ("Z", "X")
    try:
        os.kill(pid, 0)
    except PermissionError:
        return True
    except OSError:
        return False
    return True


def clean_temporaries(root: str | os.PathLike[str]) -> list[Path]:
    """Delete the temporaries that runs which no longer exist left under ``root``; returns them.

    Only files named by :func:`atomic_path` (``.msdata-tmp-<pid>-...``) are candidates, and only when
    process ``pid`` is gone: a live process's temporaries and every other file are left alone.
    """
    removed: list[Path] = []
    base = Path(root)
    if not base.is_dir():
        return removed
    for p in base.rglob(f"{TEMP_PREFIX}*"):
        m = _TEMP_RE.match(p.name)
        if m is None or not p.is_file() or p.is_symlink() or pid_alive(int(m.group(1))):
            continue
        with contextlib.suppress(OSError):
            p.unlink()
            removed.append(p)
    return removed


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str], suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success rename it onto ``path``, else delete it.

    Use it for writers that want a file name (``df.to_parquet(tmp)``, ``fig.savefig(tmp)``). The
    temporary name (``.msdata-tmp-<pid>-<random>-<name>``) ends like the final name (or with
    ``suffix``) so that libraries choosing a format by suffix behave the same. An ``OSError`` while
    writing becomes :class:`~msdata.errors.OutputWriteError` naming ``path``.
    """
    final = Path(path)
    sfx = final.suffix if suffix is None else suffix
    stem = final.name[: len(final.name) - len(final.suffix)] if final.suffix else final.name
    try:
        final.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(
            prefix=f"{TEMP_PREFIX}{os.getpid()}-", suffix=f"-{stem}{sfx}", dir=final.parent
        )
        os.close(fd)
    except OSError as err:
        raise write_error(final, err) from err
    tmp = Path(tmp_name)
    try:
        yield tmp
        # mkstemp creates the file 0600; outputs get the usual permissions (0666 minus the umask)
        umask = os.umask(0)
        os.umask(umask)
        with contextlib.suppress(FileNotFoundError):
            tmp.chmod(0o666 & ~umask)
        tmp.replace(final)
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
