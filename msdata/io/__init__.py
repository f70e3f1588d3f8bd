"""Readers and writers: recording files → :class:`msdata.Stream`.

One reader per format, all behind :func:`load`, which picks the reader by the file's *content*
(each reader has a cheap ``sniff`` looking only at the first bytes, or at the folder layout):

============  =========================================================================================
``xsens``     Xsens MT Manager ASCII exports (``.txt``/``.csv``), :mod:`msdata.io.xsens`
``columns``   generic IMU CSV with a column map (InterSense InertiaCube3 logger, phone loggers, head
              accelerometers, msdata's own CSV export), :mod:`msdata.io.columns`
``rosbag``    ROS1 ``.bag``, ROS2 bag folders (sqlite3 ``.db3`` or ``.mcap`` storage) through rosbags'
              ``AnyReader``, :mod:`msdata.io.rosbag`
``mcap``      plain MCAP files (ros2msg/CDR and JSON channels) through ``mcap``,
              :mod:`msdata.io.mcapfile`
``parquet``   msdata's own Parquet exports (frames, clock, units, rate in the file metadata),
              :mod:`msdata.io.parquetfile`
============  =========================================================================================

Every reader ends in :func:`msdata.stream.build_stream`, which validates and records the data-quality
findings. See ``docs/importers.md`` for every option.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from importlib import import_module
from pathlib import Path
from typing import TYPE_CHECKING, Any

from msdata.errors import FormatError, ParameterError, UnknownFormatError, describe
from msdata.io._common import (
    COLUMN_STREAM_OPTIONS,
    RESAVE_UTF8,
    decode_text,
    no_file_error,
    read_head,
    utf16_text,
)
from msdata.io.writers import write_columns_csv, write_mcap, write_parquet, write_rosbag1, write_xsens

if TYPE_CHECKING:
    from msdata.stream import Stream

__all__ = [
    "READERS",
    "RESAVE_UTF8",
    "ReaderInfo",
    "format_names",
    "formats",
    "load",
    "load_stream",
    "read_head",
    "reader_options",
    "select_stream",
    "sniff",
    "utf16_text",
    "write_columns_csv",
    "write_mcap",
    "write_parquet",
    "write_rosbag1",
    "write_xsens",
]

PathLike = str | os.PathLike[str]


@dataclass(frozen=True)
class ReaderInfo:
    """One entry of the reader registry.

    Attributes
    ----------
    name
        Format name, the value of ``load(..., format=name)``.
    description
        One line for ``msdata`` help texts and error messages.
    suffixes
        Usual file suffixes (informative only: the choice is made by content).
    options
        Keyword options the reader accepts.
    module
        Module holding ``sniff(path, head, options) -> bool`` and ``read(path, **options)``.
    """

    name: str
    description: str
    suffixes: tuple[str, ...]
    options: tuple[str, ...]
    module: str

    def sniff(self, path: Path, head: bytes, options: Mapping[str, Any]) -> bool:
        """Whether this reader recognises the file (cheap: header bytes / folder layout only)."""
        fn: Callable[[Path, bytes, Mapping[str, Any]], bool] = import_module(self.module).sniff
        return bool(fn(path, head, options))

    def read(self, path: Path, **options: Any) -> list[Stream]:
        """Read the file's streams."""
        fn: Callable[..., list[Stream]] = import_module(self.module).read
        return fn(path, **options)


# Options of the ``columns`` reader, kept here so that the registry can check option names without
# importing the reader.
_COLUMN_OPTIONS = (
    "columns",
    "preset",
    "delimiter",
    "comment",
    "skip_rows",
    "timezone",
    *COLUMN_STREAM_OPTIONS,
    "allow_unsorted",
)

READERS: tuple[ReaderInfo, ...] = (
    ReaderInfo(
        "xsens",
        "Xsens MT Manager ASCII export (// header lines, PacketCounter, SampleTimeFine, Acc_X ...)",
        (".txt", ".csv"),
        ("rate_hz", "reference_frame", "delimiter", "orientation", "name"),
        "msdata.io.xsens",
    ),
    ReaderInfo(
        "columns",
        "generic IMU CSV with a column map (columns=map.toml, a <file>.columns.toml sidecar or a preset)",
        (".csv", ".txt", ".tsv"),
        _COLUMN_OPTIONS,
        "msdata.io.columns",
    ),
    ReaderInfo(
        "rosbag",
        "ROS1 .bag, ROS2 bag folder (.db3 / .mcap storage) with sensor_msgs/Imu topics (rosbags)",
        (".bag", ".db3", ""),
        ("topic", "clock", "typestore", "reference_frame", "allow_unsorted"),
        "msdata.io.rosbag",
    ),
    ReaderInfo(
        "mcap",
        "plain MCAP file with sensor_msgs/Imu channels (ros2msg/CDR or JSON encoding)",
        (".mcap",),
        ("topic", "clock", "reference_frame", "allow_unsorted"),
        "msdata.io.mcapfile",
    ),
    ReaderInfo(
        "parquet",
        "msdata's Parquet export (msdata export --to parquet): one stream, frames and clock in the metadata",
        (".parquet",),
        ("name",),
        "msdata.io.parquetfile",
    ),
)

_ALIASES = {
    "csv": "columns",
    "column": "columns",
    "intersense": "columns",
    "bag": "rosbag",
    "ros": "rosbag",
    "ros1": "rosbag",
    "ros2": "rosbag",
    "rosbag1": "rosbag",
    "rosbag2": "rosbag",
    "db3": "rosbag",
    "mt": "xsens",
    "mtmanager": "xsens",
}


def formats() -> tuple[ReaderInfo, ...]:
    """The registered readers, in sniffing order."""
    return READERS


def format_names(*, aliases: bool = True) -> tuple[str, ...]:
    """Every name ``format=`` accepts: the readers' names, then (``aliases``) their aliases."""
    return (*(r.name for r in READERS), *(_ALIASES if aliases else ()))


def reader_options(name: str) -> tuple[str, ...]:
    """The options the reader called ``name`` (or an alias) accepts."""
    return _reader_by_name(name).options


def _reader_by_name(name: str) -> ReaderInfo:
    key = _ALIASES.get(name.lower(), name.lower())
    for r in READERS:
        if r.name == key:
            return r
    import difflib

    close = difflib.get_close_matches(name.lower(), list(format_names()), n=1, cutoff=0.6)
    hint = f" (did you mean {_ALIASES.get(close[0], close[0])!r}?)" if close else ""
    raise ParameterError(
        describe(
            "unknown format name",
            field="format",
            expected=" / ".join(repr(r.name) for r in READERS),
            found=repr(name) + hint,
        )
    )


def _describe_content(path: Path, head: bytes) -> str:
    if path.is_dir():
        entries = sorted(p.name for p in path.iterdir())[:8]
        return "a folder without a rosbag2 metadata.yaml" + (
            f" (it holds {', '.join(entries)}{' ...' if len(entries) == 8 else ''})"
            if entries
            else " (empty)"
        )
    if not head:
        return "an empty file (0 bytes)"
    wide = utf16_text(head)
    if wide is not None:
        return f"{wide}, which msdata does not read: {RESAVE_UTF8}"
    text = decode_text(head)
    if text is None:
        return f"binary data starting with {head[:16].hex(' ')}"
    first = next((ln for ln in text.splitlines() if ln.strip()), "")
    return f"a text file whose first line is {first[:120]!r}"


def _candidates_help() -> str:
    return "; ".join(f"{r.name!r}: {r.description}" for r in READERS)


def sniff(path: PathLike, **options: Any) -> list[str]:
    """Names of the readers that recognise ``path`` (usually exactly one).

    The ``options`` matter: a column map (``columns=...``) makes a text file readable as ``"columns"``.
    """
    p = Path(path)
    if not p.exists():
        raise no_file_error(p)
    head = read_head(p)
    return [r.name for r in READERS if r.sniff(p, head, options)]


def _choose(path: Path, fmt: str | None, options: Mapping[str, Any]) -> ReaderInfo:
    if fmt is not None:
        return _reader_by_name(fmt)
    try:
        head = read_head(path)
    except OSError as err:
        raise FormatError(describe("cannot read the file", file=path, found=str(err))) from err
    matches = [r for r in READERS if r.sniff(path, head, options)]
    if len(matches) > 1 and options:
        # options that only some readers accept settle the choice (e.g. columns= for a text file)
        narrowed = [r for r in matches if set(options) <= set(r.options)]
        if len(narrowed) == 1:
            return narrowed[0]
    if len(matches) == 1:
        return matches[0]
    if not matches:
        raise UnknownFormatError(
            describe(
                "no reader recognises this file",
                file=path,
                expected="one of the known formats (" + _candidates_help() + ")",
                found=_describe_content(path, head),
                fix="pass format=<name> (CLI: --format) to choose a reader; for a generic CSV give a "
                "column map with columns='map.toml' (CLI: --columns) or put one beside the file as "
                f"'{path.name}.columns.toml'",
            )
        )
    names = ", ".join(repr(r.name) for r in matches)
    raise UnknownFormatError(
        describe(
            "several readers recognise this file",
            file=path,
            expected="exactly one matching reader",
            found=f"{len(matches)} candidates: {names}",
            fix=f"choose one with format=<name> (CLI: --format), one of {names}",
        )
    )


def _check_options(reader: ReaderInfo, path: Path, options: Mapping[str, Any]) -> None:
    unknown = sorted(set(options) - set(reader.options))
    if unknown:
        raise ParameterError(
            describe(
                f"option(s) not accepted by the {reader.name!r} reader",
                file=path,
                field=", ".join(unknown),
                expected="one of " + ", ".join(reader.options),
                found=", ".join(f"{k}={options[k]!r}" for k in unknown),
            )
        )


def load(path: PathLike, format: str | None = None, **options: Any) -> list[Stream]:
    """Read every stream of a recording file (format sniffed from the content).

    Parameters
    ----------
    path
        A file (Xsens export, CSV, ROS1 ``.bag``, ``.mcap``, ``.db3``) or a ROS2 bag folder.
    format
        Force a reader by name (``"xsens"``, ``"columns"``, ``"rosbag"``, ``"mcap"``); by default the
        one reader whose ``sniff`` recognises the content is used.
    **options
        Reader options (see ``docs/importers.md``), e.g. ``rate_hz=`` for Xsens exports without an
        ``Update Rate`` line, ``topic=``/``clock=`` for bags, ``columns="map.toml"`` for CSVs.

    Returns
    -------
    list of Stream
        One stream per sensor (ROS topic, Xsens device, column-map stream), times in s since the
        stream's ``epoch_ns``, SI units, findings attached.

    Raises
    ------
    UnknownFormatError
        No reader, or several, recognise the file (the message lists the candidates).
    FormatError
        The file is broken or its content does not fit its format.
    ParameterError
        An option is unknown to the chosen reader or has an invalid value.
    """
    p = Path(path)
    if not p.exists():
        raise no_file_error(p)
    reader = _choose(p, format, options)
    _check_options(reader, p, options)
    return reader.read(p, **options)


def load_stream(path: PathLike, stream: str | None = None, **options: Any) -> Stream:
    """Read exactly one stream of a file: the only one, or the one named ``stream``.

    ``stream`` matches a stream name exactly, or a ROS topic with or without its leading slash.
    The error lists the stream names when there are several and none was chosen.
    """
    return select_stream(load(path, **options), stream, path)


def select_stream(streams: list[Stream], stream: str | None, path: PathLike) -> Stream:
    """The one stream of ``streams`` (what :func:`load` returned for ``path``) that :func:`load_stream`
    returns: the only one, or the one named ``stream`` (a ROS topic with or without its leading slash)."""
    names = [s.name for s in streams]
    if stream is None:
        if len(streams) == 1:
            return streams[0]
        raise ParameterError(
            describe(
                "the file holds several streams",
                file=path,
                field="stream",
                expected="exactly one stream, or stream=<name>",
                found=", ".join(repr(n) for n in names),
                fix="pass stream=<name>",
            )
        )
    for s in streams:
        if s.name == stream or s.name.lstrip("/") == stream.lstrip("/"):
            return s
    raise ParameterError(
        describe(
            "no stream of that name",
            file=path,
            field="stream",
            expected="one of " + ", ".join(repr(n) for n in names),
            found=repr(stream),
        )
    )
