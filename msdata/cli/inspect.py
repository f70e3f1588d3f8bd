"""``msdata inspect`` and ``msdata export``: look into a recording, or write its streams as tables."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Annotated, Any

import typer

from msdata.cli._app import app

_FORMAT_HELP = "force a reader: xsens, columns, rosbag, mcap or parquet (default: sniffed from the content)"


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


def _message(err: BaseException) -> str:
    return " ".join(str(err).split()) if not isinstance(err, OSError) else f"{err.filename}: {err.strerror}"


def _fail(err: BaseException) -> typer.Exit:
    typer.echo(f"msdata: error: {_message(err)}", err=True)
    return typer.Exit(code=2)


def _load(
    file: Path, fmt: str | None, opts: dict[str, Any], *, as_json: bool = False
) -> tuple[list[Any], str]:
    """The streams and the reader's name; on error a one-paragraph message (stderr) or, with
    ``as_json``, the error as JSON on stdout; exit code 2 either way."""
    from msdata.errors import MsdataError
    from msdata.io import load, sniff

    try:
        streams = load(file, format=fmt, **opts)
    except (MsdataError, OSError) as err:
        if as_json:
            doc = {"file": str(file), "error": {"type": type(err).__name__, "message": _message(err)}}
            typer.echo(json.dumps(doc, indent=2))
            raise typer.Exit(code=2) from err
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
    """Show what a recording holds: streams, rates, clock, frames, findings.

    For each IMU stream: samples, rate, duration, start (ISO-8601 UTC and epoch ns), clock,
    quantities, frames, orientation reference, how the sensor sits (tilted or upside down) and
    findings; for a bag or MCAP file every topic, the non-IMU ones counted and named.

    Exit code 2 when the file cannot be read (with --json the error is JSON on stdout).
    """
    from msdata.inspection import inspect_file

    opts = _options(topic=topic, clock=clock, columns=columns, rate_hz=rate_hz, typestore=typestore)
    streams, name = _load(file, fmt, opts, as_json=as_json)
    doc = inspect_file(file, streams, name)
    if as_json:
        typer.echo(json.dumps(_finite(doc), indent=2, allow_nan=False))
        return
    for line in _text(doc):
        typer.echo(line)


def _stated(s: dict[str, Any]) -> str:
    """What the file states when the stream's rate (then the median interval's) is not it: a stated rate
    more than RATE_TRUST off the times (``rate_mismatch``)."""
    nominal = s.get("nominal_rate_hz")
    return (
        f" (median interval; the file states {nominal:.4g} Hz)" if nominal and nominal != s["rate_hz"] else ""
    )


def _text(doc: dict[str, Any]) -> list[str]:
    n = len(doc["streams"])
    lines = [f"{doc['file']}  [{doc['format']}]  {n} IMU stream{'s' if n != 1 else ''}"]
    for s in doc["streams"]:
        start = (
            f"start {s['start_utc']} ({s['start_ns']} ns)"
            if s["start_utc"]
            else (f"start {s['start_ns']} ns (not an absolute time)")
        )
        lines.append(
            f"  {s['name']}: {s['n_samples']} sample{'s' if s['n_samples'] != 1 else ''}, "
            f"{s['rate_hz']:.4g} Hz{_stated(s)}, {s['duration_s']:.3f} s, {start} on {s['clock']!r}, "
            f"[{', '.join(s['quantities'])}], axes {s['sensor_axes']}"
            + (f", frame {s['frame_id']!r}" if s["frame_id"] else "")
            + (f", orientation reference {s['reference_frame']}" if s["reference_frame"] else "")
        )
        att = s["attitude"]
        if att and att["note"]:
            lines.append(f'    NOTE {att["note"]}; give its mounting in the manifest (or "estimate")')
        for f in s["findings"]:
            cnt = f" (count {f['count']})" if f["count"] is not None else ""
            lines.append(f"    {f['severity'].upper()} {f['code']}: {f['message']}{cnt}")
    if doc["channels"] is not None:
        other = doc["other_channels"]
        lines.append(f"  {len(doc['channels'])} topics, {other['count']} not IMU:")
        for c in doc["channels"]:
            count = f"{c['count']} messages" if c["count"] is not None else "messages not indexed"
            lines.append(f"    {c['name']}  {c['type']}  {count}" + ("" if c["imu"] else "  (not read)"))
    return lines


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
    """Write every stream of a recording as a table (Parquet or CSV).

    One row per sample, in OUT/<file>__<stream>.<ext>.

    Parquet exports carry the frames, clock, units and rate in the file metadata and CSV exports get a
    .columns.toml sidecar, so msdata inspect and msdata.load read them back as they were.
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
