"""``msdata inspect`` and ``msdata export``: look into a recording, or write its streams as tables."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Annotated, Any

import typer

from msdata.cli import app

_FORMAT_HELP = "force a reader: xsens, columns, rosbag or mcap (default: sniffed from the content)"


def _options(
    *,
    topic: list[str] | None,
    clock: str | None,
    columns: Path | None,
    rate_hz: float | None,
    typestore: str | None,
) -> dict[str, Any]:
    opts: dict[str, Any] = {}
    if topic:
        opts["topic"] = topic if len(topic) > 1 else topic[0]
    if clock is not None:
        opts["clock"] = clock
    if columns is not None:
        opts["columns"] = str(columns)
    if rate_hz is not None:
        opts["rate_hz"] = rate_hz
    if typestore is not None:
        opts["typestore"] = typestore
    return opts


def _fail(err: BaseException) -> typer.Exit:
    msg = " ".join(str(err).split()) if not isinstance(err, OSError) else f"{err.filename}: {err.strerror}"
    typer.echo(f"msdata: error: {msg}", err=True)
    return typer.Exit(code=2)


def _load(file: Path, fmt: str | None, opts: dict[str, Any]) -> tuple[list[Any], str]:
    from msdata.errors import MsdataError
    from msdata.io import load, sniff

    try:
        streams = load(file, format=fmt, **opts)
    except (MsdataError, OSError) as err:
        raise _fail(err) from err
    name = fmt
    if name is None:
        try:
            names = sniff(file, **opts)
        except (MsdataError, OSError):
            names = []
        name = names[0] if len(names) == 1 else (streams[0].format if streams else "unknown")
    return streams, name


TopicOpt = Annotated[
    list[str] | None,
    typer.Option("--topic", "-t", help="ROS/MCAP topic to read (repeatable); default every Imu topic"),
]
ClockOpt = Annotated[str | None, typer.Option("--clock", help="bag clock: 'header' (header.stamp) or 'log'")]
ColumnsOpt = Annotated[Path | None, typer.Option("--columns", help="column-map TOML for a generic CSV")]
RateOpt = Annotated[
    float | None, typer.Option("--rate-hz", help="sample rate, Hz, for Xsens exports without one")
]
FormatOpt = Annotated[str | None, typer.Option("--format", "-f", help=_FORMAT_HELP)]
TypestoreOpt = Annotated[
    str | None, typer.Option("--typestore", help="rosbags typestore for ROS2 bags without definitions")
]


@app.command("inspect")
def inspect_cmd(
    *,
    file: Annotated[Path, typer.Argument(help="recording file or ROS2 bag folder")],
    as_json: Annotated[bool, typer.Option("--json", help="print JSON instead of a summary")] = False,
    fmt: FormatOpt = None,
    topic: TopicOpt = None,
    clock: ClockOpt = None,
    columns: ColumnsOpt = None,
    rate_hz: RateOpt = None,
    typestore: TypestoreOpt = None,
) -> None:
    """Summarise the streams of a recording: samples, rate, duration, clock, quantities, findings."""
    streams, name = _load(
        file, fmt, _options(topic=topic, clock=clock, columns=columns, rate_hz=rate_hz, typestore=typestore)
    )
    if as_json:
        doc = {"file": str(file), "format": name, "streams": [_finite(s.summary()) for s in streams]}
        typer.echo(json.dumps(doc, indent=2, allow_nan=False))
        return
    typer.echo(f"{file}  [{name}]  {len(streams)} stream{'s' if len(streams) != 1 else ''}")
    for s in streams:
        q = ", ".join(s.quantities)
        typer.echo(
            f"  {s.name}: {s.n_samples} samples, {s.rate_hz:.4g} Hz, {s.duration_s:.3f} s, "
            f"start {s.start_ns} ns on {s.clock!r}, [{q}]"
            + (f", frame {s.frame_id!r}" if s.frame_id else "")
            + (f", orientation reference {s.reference_frame}" if s.quat is not None else "")
        )
        for f in s.findings:
            n = f" (count {f.count})" if f.count is not None else ""
            typer.echo(f"    {f.severity.upper()} {f.code}: {f.message}{n}")


def _finite(obj: Any) -> Any:
    """Strict JSON: a non-finite float (the rate of a one-sample stream) becomes null."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_finite(v) for v in obj]
    return obj


def _safe(name: str) -> str:
    return re.sub(r"[^0-9A-Za-z._-]+", "_", name).strip("_") or "stream"


@app.command("export")
def export_cmd(
    *,
    file: Annotated[Path, typer.Argument(help="recording file or ROS2 bag folder")],
    to: Annotated[str, typer.Option("--to", help="table format: parquet or csv")] = "parquet",
    out: Annotated[Path, typer.Option("--out", "-o", help="output folder")] = Path("msdata-out"),
    fmt: FormatOpt = None,
    topic: TopicOpt = None,
    clock: ClockOpt = None,
    columns: ColumnsOpt = None,
    rate_hz: RateOpt = None,
    typestore: TypestoreOpt = None,
) -> None:
    """Write every stream as a tidy table (``Stream.to_frame()``): ``<out>/<file>__<stream>.<ext>``.

    Parquet exports carry the frames, clock, units and rate in the file metadata and CSV exports get a
    ``.columns.toml`` sidecar, so ``msdata inspect`` and ``msdata.load`` read them back as they were.
    """
    from msdata.errors import ParameterError
    from msdata.fileio import atomic_path, atomic_write_text
    from msdata.io import write_parquet

    if to not in ("parquet", "csv"):
        raise _fail(ParameterError(f"--to must be 'parquet' or 'csv', not {to!r}"))
    streams, _ = _load(
        file, fmt, _options(topic=topic, clock=clock, columns=columns, rate_hz=rate_hz, typestore=typestore)
    )
    written = []
    try:
        for s in streams:
            target = out / f"{_safe(file.stem if file.is_file() else file.name)}__{_safe(s.name)}.{to}"
            if to == "parquet":
                write_parquet(target, s)
            else:
                df = s.to_frame()
                with atomic_path(target) as tmp:
                    df.to_csv(tmp, index=False)
                atomic_write_text(target.with_name(target.name + ".columns.toml"), _sidecar(s, df.columns))
            written.append(target)
    except OSError as err:
        raise _fail(err) from err
    for w in written:
        typer.echo(str(w))


def _sidecar(s: Any, cols: Any) -> str:
    """Column map of an exported CSV (preset ``msdata`` plus the stream's metadata)."""
    lines = [
        "# column map written by `msdata export` (see docs/importers.md)",
        'preset = "msdata"',
        "",
        "[[stream]]",
        f"name = {json.dumps(s.name)}",
        f'reference_frame = "{s.reference_frame}"',
        f'sensor_axes = "{s.sensor_axes}"',
        f'vector_frame = "{s.vector_frame}"',
        f"clock = {json.dumps(s.clock)}",
    ]
    if s.nominal_rate_hz:
        lines.append(f"rate_hz = {float(s.nominal_rate_hz)!r}")
    return "\n".join(lines) + "\n"
