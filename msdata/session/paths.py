"""Path resolution and what can be checked of a recording without reading it.

A manifest path is relative to the session folder (or absolute); it may not climb out of the session
folder or of the ``[session] recordings`` folder (:func:`_resolve_path`). With file checks on, the file
must exist and be readable, a folder is only valid as a ROS 2 bag, and the reader's format, options and
column map are checked (:func:`_check_input`).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal

from msdata.errors import MsdataError
from msdata.session.checker import _Checker
from msdata.session.model import SensorSpec
from msdata.session.wording import _hint


def _resolve_path(ck: _Checker, table: Mapping[str, Any], key: str, where: str) -> Path | None:
    """The path ``table[key]`` names, resolved against the session folder: ``None`` (and a problem)
    when it is not a string, is empty, climbs out of the folders recordings may be in, is a broken
    link or a loop, or (with ``ck.check_files``) cannot be read; a missing file is a problem too."""
    val = ck.get(table, key, where, str, required=True, what="a file path (string)")
    if val is None:
        return None
    if not val.strip():
        ck.add(where, f"key {key!r}: empty file path")
        return None
    p = Path(val).expanduser()
    full = p if p.is_absolute() else ck.root / p
    if not p.is_absolute() and not any(_lexically_inside(full, r) for r in ck.roots):
        ck.add(
            where,
            f"key {key!r}: {val!r} climbs out of the session folder (to {os.path.normpath(full)}): "
            "give an absolute path, or declare the folder the recordings live in with "
            "[session] recordings = '...'",
        )
        return None
    if ck.check_files and full.is_symlink() and not full.exists():
        try:
            full.resolve(strict=True)
        except FileNotFoundError:
            ck.add(where, f"key {key!r}: {val!r} is a broken symbolic link (to {full.readlink()})")
            return None
        except (RuntimeError, OSError):
            pass  # a loop: reported below
    try:
        full = full.resolve()
    except (RuntimeError, OSError) as err:  # RuntimeError: a symlink loop (Python < 3.13)
        ck.add(where, f"key {key!r}: {val!r} is a symbolic link loop ({err})")
        return None
    if ck.check_files:
        problem = _path_problem(full)
        if problem == "file not found":
            ck.add(where, f"file not found: {val!r} (resolved to {full})")
            return full
        if problem:
            ck.add(where, f"key {key!r}: {val!r} {problem} (resolved to {full})")
            return None
    return full


def _lexically_inside(path: Path, folder: Path) -> bool:
    """Whether ``path`` with its ``..`` resolved as text (symbolic links not followed) lies in ``folder``."""
    return Path(os.path.normpath(path)).is_relative_to(os.path.normpath(folder))


def _path_problem(full: Path) -> str | None:
    """Why a manifest path cannot be read (``None`` when it can): missing, a symbolic link loop or a
    broken link, not a regular file or folder, or unreadable (its first byte is read)."""
    import errno
    import stat

    try:
        st = full.stat()
    except FileNotFoundError:
        return "is a broken symbolic link" if full.is_symlink() else "file not found"
    except OSError as err:
        if err.errno == errno.ELOOP:
            return "is a symbolic link loop"
        return f"cannot be read ({err.strerror or err})"
    if stat.S_ISDIR(st.st_mode):
        try:
            next(full.iterdir(), None)
        except OSError as err:
            return f"is a folder that cannot be read ({err.strerror or err})"
        return None
    if not stat.S_ISREG(st.st_mode):
        return "is not a regular file (a device, pipe or socket)"
    try:
        with full.open("rb") as fh:
            fh.read(1)
    except OSError as err:
        return f"cannot be read ({err.strerror or err})"
    return None


def _entry_options(
    ck: _Checker, sensor: SensorSpec | None, options: Mapping[str, Any], where: str
) -> dict[str, Any]:
    """The sensor's reader options with the entry's over them; a ``columns`` map file resolved as a path
    relative to the manifest folder, like the data files."""
    merged = {**(sensor.options if sensor is not None else {}), **options}
    if isinstance(merged.get("columns"), str):
        reported = len(ck.problems)
        cpath = _resolve_path(ck, merged, "columns", f"{where}, options")
        if cpath is not None and ck.check_files and cpath.is_dir():
            ck.add(
                f"{where}, options",
                f"key 'columns': {merged['columns']!r} is a folder, expected a column-map TOML file",
            )
        # a path with a problem (reported once, here) is not read again by the column-map check
        merged["columns"] = str(cpath) if cpath is not None and len(ck.problems) == reported else None
    return merged


def _check_format(ck: _Checker, raw: Mapping[str, Any], where: str) -> str | Literal[False] | None:
    """The ``format`` of a sensor or an entry: ``None`` when absent (sniffed from the content), ``False``
    (and a problem with a "did you mean") when it names no reader."""
    from msdata.io import format_names

    fmt = ck.get(raw, "format", where, str)
    if fmt is None:
        return None if "format" not in raw else False
    names = format_names()
    if fmt.lower() not in names:
        ck.add(
            where,
            f"key 'format': unknown format {fmt!r}{_hint(fmt.lower(), names)}; known formats: "
            + ", ".join(repr(n) for n in format_names(aliases=False)),
        )
        return False
    return str(fmt)


def _check_options(ck: _Checker, options: Mapping[str, Any], fmt: str, where: str) -> None:
    """Option names the reader of ``fmt`` does not accept (each with a "did you mean")."""
    from msdata.io import reader_options

    accepted = reader_options(fmt)
    for k in options:
        if k not in accepted:
            ck.add(
                f"{where}, options",
                f"option {k!r} is not accepted by the {fmt!r} reader{_hint(k, accepted)}; accepted: "
                + ", ".join(accepted),
            )


def _check_input(
    ck: _Checker,
    where: str,
    path: Path,
    fmt: str | None,
    options: Mapping[str, Any],
    sensor_options: set[str],
) -> None:
    """What can be checked of a data file without reading it: a folder only as a ROS2 bag, UTF-16 text,
    the reader's options when the format is sniffed, and the column map a CSV will be read with."""
    from msdata.io import RESAVE_UTF8, read_head, reader_options, sniff, utf16_text

    if not path.exists():
        return  # reported already
    if path.is_dir():
        if not (path / "metadata.yaml").is_file():
            ck.add(
                where,
                f"file {path.name!r} is a folder, expected a recording file (a folder is only valid as a "
                f"ROS2 bag holding metadata.yaml) (resolved to {path})",
            )
        return
    head = read_head(path)
    wide = utf16_text(head)
    if wide is not None:
        ck.add(where, f"file {path.name!r} is {wide}, which msdata does not read: {RESAVE_UTF8} ({path})")
        return
    if fmt is None:
        try:
            found = sniff(path, **options)
        except MsdataError:
            return
        if len(found) != 1:
            return  # the reader says why at run time
        fmt = found[0]
        accepted = reader_options(fmt)
        unknown = [k for k in options if k not in accepted]
        for k in unknown:
            side = "the sensor's" if k in sensor_options else "the"
            ck.add(
                f"{where}, options",
                f"{side} option {k!r} is not accepted by the {fmt!r} reader this file needs"
                f"{_hint(k, accepted)}; accepted: " + ", ".join(accepted),
            )
    if fmt.lower() in ("columns", "csv", "column", "intersense"):
        problem = _column_map_problem(path, options)
        if problem:
            ck.add(where, problem)


def _column_map_problem(path: Path, options: Mapping[str, Any]) -> str | None:
    """The error the column map a CSV would be read with gives (options, sidecar or preset), or ``None``."""
    from msdata.io.columns import parse_column_map, sidecar_path

    cmap = options.get("columns")
    preset = options.get("preset")
    try:
        if isinstance(cmap, str | Mapping):
            parse_column_map(cmap if isinstance(cmap, Mapping) else Path(cmap))
        elif sidecar_path(path).is_file() and preset is None:
            parse_column_map(sidecar_path(path))
        elif isinstance(preset, str):
            parse_column_map({"preset": preset}, str(path))
    except MsdataError as err:
        return f"column map: {err}"
    return None
