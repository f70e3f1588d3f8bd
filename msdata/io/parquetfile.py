"""Reader for msdata's own Parquet exports (``msdata export --to parquet``, :func:`msdata.io.write_parquet`).

A Parquet export holds one stream: the columns of ``Stream.to_frame()`` (``t_s``, ``time_ns``,
``acc_*_m_s2``, ``gyr_*_rad_s``, ``quat_w..z``, extras) and, in the file's key-value metadata under
``msdata``, a JSON document with the frames, clock, units and rate
(:func:`parquet_metadata`). Reading it back gives a stream identical to the exported one (same times, samples,
epoch, clock, frames, rate, extras and units); ``source`` becomes the Parquet file and ``format``
``"parquet"`` (the original file and reader are in the log).
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from msdata.errors import FormatError, describe
from msdata.fileio import atomic_path
from msdata.io._common import Library, PathLike, library_errors
from msdata.io.registry import register

if TYPE_CHECKING:
    from msdata.stream import Stream

__all__ = [
    "PARQUET_METADATA_KEY",
    "READER",
    "ParquetOptions",
    "parquet_metadata",
    "read",
    "sniff",
    "write_parquet",
]

MAGIC = b"PAR1"
PARQUET_METADATA_KEY = b"msdata"
"""Key of the JSON document in a Parquet export's file metadata (read by :func:`read`)."""


@dataclass(frozen=True)
class ParquetOptions:
    """Options of the ``parquet`` reader."""

    name: str | None = None
    """Stream name; default the exported stream's."""


def _arrow_errors() -> tuple[type[BaseException], ...]:
    import pyarrow as pa

    return (pa.ArrowException, OSError)


PYARROW = Library(("pyarrow",), _arrow_errors)
"""pyarrow reading a Parquet file (``ArrowInvalid``, ``ArrowIOError`` ...)."""


def sniff(path: Path, head: bytes, options: Mapping[str, Any]) -> bool:
    """A file starting with the Parquet magic bytes ``PAR1``."""
    return not path.is_dir() and head[:4] == MAGIC


def _metadata(path: Path, table: Any) -> dict[str, Any]:
    kv = table.schema.metadata or {}
    raw = kv.get(PARQUET_METADATA_KEY)
    if raw is None:
        keys = ", ".join(repr(k.decode(errors="replace")) for k in kv)
        raise FormatError(
            describe(
                "Parquet file without msdata metadata",
                file=path,
                field="msdata",
                expected="an msdata Parquet export (key 'msdata' in the file metadata: frames, clock, units)",
                found=f"keys {keys}" if keys else "no key-value metadata",
                fix="read the table with pandas and build the stream with msdata.build_stream, or export the "
                "recording again with `msdata export --to parquet`",
            )
        )
    try:
        meta = json.loads(raw)
    except json.JSONDecodeError as err:
        raise FormatError(
            describe("invalid msdata metadata", file=path, field="msdata", found=str(err))
        ) from err
    if not isinstance(meta, dict) or meta.get("schema") != 1:
        raise FormatError(
            describe(
                "unknown msdata metadata",
                file=path,
                field="msdata.schema",
                expected="schema 1",
                found=repr(meta.get("schema") if isinstance(meta, dict) else meta),
            )
        )
    return meta


def _block(path: Path, cols: Mapping[str, Any], names: list[str]) -> Any:
    present = [n in cols for n in names]
    if not any(present):
        return None
    if not all(present):
        missing = [n for n, p in zip(names, present, strict=True) if not p]
        raise FormatError(
            describe("incomplete quantity", file=path, field=", ".join(missing), expected="every component")
        )
    return np.column_stack([np.asarray(cols[n], dtype=np.float64) for n in names])


def read(path: Path, options: ParquetOptions) -> list[Stream]:
    """Read a Parquet export back into its one stream (see the module notes); ``name=`` renames it."""
    import pyarrow.parquet as pq

    from msdata.stream import build_stream

    with library_errors(path, PYARROW, "cannot read the Parquet file", found=str):
        table = pq.read_table(path)
    meta = _metadata(path, table)
    cols = {n: table.column(n).to_numpy() for n in table.column_names}
    if "t_s" not in cols:
        raise FormatError(describe("no time column", file=path, field="t_s", found=", ".join(cols)))
    extras = {
        v["name"]: np.asarray(cols[c], dtype=np.float64) for c, v in meta["extras"].items() if c in cols
    }
    units = {v["name"]: v["unit"] for c, v in meta["extras"].items() if c in cols and v["unit"]}
    origin = meta.get("exported_from") or {}
    return [
        build_stream(
            name=str(options.name or meta["name"]),
            t_s=np.asarray(cols["t_s"], dtype=np.float64),
            epoch_ns=int(meta["epoch_ns"]),
            acc=_block(path, cols, [f"acc_{a}_m_s2" for a in "xyz"]),
            gyr=_block(path, cols, [f"gyr_{a}_rad_s" for a in "xyz"]),
            quat=_block(path, cols, [f"quat_{c}" for c in "wxyz"]),
            quat_order="wxyz",
            extras=extras,
            extras_units=units,
            log=[f"read from a Parquet export of {origin.get('source')!r} ({origin.get('format')} reader)"],
            source=str(path),
            format="parquet",
            device=str(meta.get("device", "")),
            frame_id=str(meta.get("frame_id", "")),
            clock=str(meta.get("clock", "unknown")),
            nominal_rate_hz=meta.get("nominal_rate_hz"),
            reference_frame=str(meta.get("reference_frame", "unknown")),
            sensor_axes=str(meta.get("sensor_axes", "unknown")),
            vector_frame=str(meta.get("vector_frame", "sensor")),
        )
    ]


# ------------------------------------------------------------------------------------------- writer
_PARQUET_UNITS = {"t_s": "s", "time_ns": "ns"}


def parquet_metadata(stream: Stream, columns: Sequence[str]) -> dict[str, Any]:
    """The JSON document a Parquet export carries: the stream's metadata (frames, clock, rate, units) and
    which column holds which extra."""
    units = dict(_PARQUET_UNITS)
    units.update({c: "m/s2" for c in columns if c.startswith("acc_")})
    units.update({c: "rad/s" for c in columns if c.startswith("gyr_")})
    units.update({c: "1" for c in columns if c.startswith("quat_")})
    extras = {}
    for key in stream.extras:
        unit = stream.extras_units.get(key, "")
        col = f"{key}_{unit}" if unit and not key.endswith(unit) else key
        extras[col] = {"name": key, "unit": unit}
        units[col] = unit
    return {
        "schema": 1,
        "name": stream.name,
        "epoch_ns": int(stream.epoch_ns),
        "clock": stream.clock,
        "nominal_rate_hz": stream.nominal_rate_hz,
        "reference_frame": stream.reference_frame,
        "sensor_axes": stream.sensor_axes,
        "vector_frame": stream.vector_frame,
        "device": stream.device,
        "frame_id": stream.frame_id,
        "exported_from": {"source": stream.source, "format": stream.format},
        "quantities": list(stream.quantities),
        "quat_order": "wxyz",
        "units": units,
        "extras": extras,
    }


def write_parquet(path: PathLike, stream: Stream) -> Path:
    """Write one stream as a Parquet table (``Stream.to_frame()``) whose file metadata carries the frames,
    clock, units and rate, so that :func:`msdata.load` reads it back to an identical stream.

    The key ``msdata`` of the Parquet key-value metadata holds a JSON document
    (:func:`parquet_metadata`): ``name``, ``epoch_ns`` (integer ns of ``t_s = 0`` on ``clock``),
    ``clock``, ``nominal_rate_hz``, ``reference_frame``, ``sensor_axes``, ``vector_frame``, ``device``,
    ``frame_id``, ``units`` (column → unit), ``extras`` (column → extra name and unit) and
    ``exported_from`` (the original file and reader). ``t_s`` (float64 s since the epoch) is the time
    read back; ``time_ns`` (int64 ns on the clock) is there for other tools.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    df = stream.to_frame()
    table = pa.Table.from_pandas(df, preserve_index=False)
    meta = dict(table.schema.metadata or {})
    meta[PARQUET_METADATA_KEY] = json.dumps(parquet_metadata(stream, list(df.columns))).encode()
    table = table.replace_schema_metadata(meta)
    out = Path(path)
    with atomic_path(out) as tmp:
        pq.write_table(table, tmp)
    return out


READER = register(
    "parquet",
    "msdata's Parquet export (msdata export --to parquet): one stream, frames and clock in the metadata",
    options=ParquetOptions,
    sniff=sniff,
    read=read,
    write=write_parquet,
    suffixes=(".parquet",),
)
