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

Each format module declares its ``sniff``, its ``read``, its writer and an options dataclass, and
registers them (:func:`msdata.io.registry.register`); importing this package imports the built-in
modules in the sniffing order above. Every reader ends in :func:`msdata.stream.build_stream`, which
validates and records the data-quality findings. See ``docs/importers.md`` for every option.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from msdata.errors import FormatError, ParameterError, UnknownFormatError, describe

# The built-in readers register themselves when imported: the order of this line is the sniffing order.
# isort: off
from msdata.io import xsens, columns, rosbag, mcapfile, parquetfile  # noqa: F401

# isort: on
from msdata.io._common import (
    RESAVE_UTF8,
    PathLike,
    TomlTooDeepError,
    decode_text,
    no_file_error,
    read_head,
    same_topic,
    toml_loads,
    undecodable_text,
    utf16_text,
)
from msdata.io.columns import write_columns_csv
from msdata.io.mcapfile import write_mcap
from msdata.io.parquetfile import write_parquet
from msdata.io.registry import ReaderInfo, format_names, reader_by_name, readers, register, unregister
from msdata.io.rosbag import write_rosbag1
from msdata.io.xsens import write_xsens

if TYPE_CHECKING:
    from msdata.stream import Stream

__all__ = [
    "READERS",
    "RESAVE_UTF8",
    "ReaderInfo",
    "TomlTooDeepError",
    "format_names",
    "formats",
    "load",
    "load_stream",
    "read_head",
    "reader_options",
    "register",
    "select_stream",
    "sniff",
    "toml_loads",
    "unregister",
    "utf16_text",
    "write_columns_csv",
    "write_mcap",
    "write_parquet",
    "write_rosbag1",
    "write_xsens",
]

READERS: tuple[ReaderInfo[Any], ...] = readers()
"""The built-in readers, in sniffing order (:func:`formats` also lists readers registered later)."""


def formats() -> tuple[ReaderInfo[Any], ...]:
    """The registered readers, in sniffing order."""
    return readers()


def reader_options(name: str) -> tuple[str, ...]:
    """The options the reader called ``name`` (or an alias) accepts: the fields of its options
    dataclass."""
    return reader_by_name(name).options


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
        return undecodable_text(head) or f"binary data starting with {head[:16].hex(' ')}"
    first = next((ln for ln in text.splitlines() if ln.strip()), "")
    shown = first if len(first) <= 40 else first[:40] + "…"  # enough to tell the format, no more content
    return f"a text file whose first line is {shown!r}"


def _candidates_help() -> str:
    return "; ".join(f"{r.name!r}: {r.description}" for r in readers())


def sniff(path: PathLike, **options: Any) -> list[str]:
    """Names of the readers that recognise ``path`` (usually exactly one).

    The ``options`` matter: a column map (``columns=...``) makes a text file readable as ``"columns"``.
    """
    p = Path(path)
    if not p.exists():
        raise no_file_error(p)
    head = read_head(p)
    return [r.name for r in readers() if r.sniff(p, head, options)]


def _choose(path: Path, fmt: str | None, options: Mapping[str, Any]) -> ReaderInfo[Any]:
    try:
        head = read_head(path)  # refuses FIFOs and devices whatever the format
    except OSError as err:
        raise FormatError(describe("cannot read the file", file=path, found=str(err))) from err
    if fmt is not None:
        return reader_by_name(fmt)
    matches = [r for r in readers() if r.sniff(path, head, options)]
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


def load(path: PathLike, format: str | None = None, **options: Any) -> list[Stream]:
    """Read every stream of a recording file (format sniffed from the content).

    Parameters
    ----------
    path
        A file (Xsens export, CSV, ROS1 ``.bag``, ``.mcap``, ``.db3``, Parquet export) or a ROS2 bag
        folder.
    format
        Force a reader by name (``"xsens"``, ``"columns"``, ``"rosbag"``, ``"mcap"``, ``"parquet"``) or
        alias; by default the one reader whose ``sniff`` recognises the content is used.
    **options
        Reader options: the fields of the chosen reader's options dataclass (see ``docs/importers.md``),
        e.g. ``rate_hz=`` for Xsens exports without an ``Update Rate`` line, ``topic=``/``clock=`` for
        bags, ``columns="map.toml"`` for CSVs.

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
        An option is unknown to the chosen reader (with the closest accepted name) or has an invalid
        value.
    """
    p = Path(path)
    if not p.exists():
        raise no_file_error(p)
    reader = _choose(p, format, options)
    return reader.read(p, reader.make_options(p, options))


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
        if same_topic(s.name, stream):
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
