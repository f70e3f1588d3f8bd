"""``msdata plot``: a recording (or a drive of a session) over time, with the runs and still periods the
pipeline finds, to choose or check run windows. No science here: :mod:`msdata.pipeline.overview` and
:mod:`msdata.report` do the work.

A recording with several streams (a SensorLog CSV: accelerometer, gyro, motion) is read as one vehicle
IMU whose sources are its streams: the first stream with acceleration, then the first stream giving each
quantity it lacks (rotation rate, orientation, speed), so that every panel a stream can give is drawn
and labelled with that stream."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Annotated, Any

import typer

from msdata.cli._app import app


def _fail(message: str, code: int = 2) -> typer.Exit:
    typer.echo(f"msdata: {message}", err=True)
    return typer.Exit(code)


def _quantities(s: Any) -> list[str]:
    from msdata.frames import vehicle_speed

    have = {"acc": s.acc is not None, "gyr": s.gyr is not None, "orientation": s.quat is not None}
    have["speed"] = vehicle_speed(s) is not None
    return [q for q, ok in have.items() if ok]


def _sources(streams: list[Any], topic: str | None) -> tuple[list[tuple[Any, list[str]]], list[str]]:
    """The streams read as the vehicle IMU, each with the quantities taken from it (all of the first's),
    and a line for each stream left out."""
    chosen = next((s for s in streams if topic in (None, s.name) and s.acc is not None), None)
    if chosen is None:
        from msdata.errors import ParameterError

        found = ", ".join(f"{s.name} ({', '.join(s.quantities)})" for s in streams) or "no stream"
        want = f"a stream with acceleration named {topic!r}" if topic else "a stream with acceleration"
        raise ParameterError(f"no stream to plot: expected {want}, found {found}")
    taken = [(chosen, _quantities(chosen))]
    have = set(taken[0][1])
    skipped = []
    for s in streams:
        if s is chosen or topic is not None:
            continue
        new = [q for q in _quantities(s) if q not in have]
        if new:
            taken.append((s, new))
            have.update(new)
        else:
            skipped.append(
                f"stream {s.name!r} not drawn: what it gives is drawn from another (--topic {s.name})"
            )
    return taken, skipped


def _load(path: Path, columns: Path | None, opts: dict[str, Any]) -> list[Any]:
    """The streams of a recording; an error reading it with a column map names the map (``--columns``)."""
    import msdata
    from msdata.errors import MsdataError

    try:
        return msdata.load(path, **opts)
    except MsdataError as err:
        if columns is None or opts["columns"] in str(err):
            raise
        raise _fail(f"--columns {columns}: {err}") from err


def _recording_manifest(
    target: Path, topic: str | None, columns: Path | None
) -> tuple[dict[str, Any], dict[str, str], set[str], list[str]]:
    """A one-drive manifest for one recording (runs detected), the stream each panel comes from (when
    the file has several), the quantities its streams give and the streams left out."""
    from msdata.report import QUANTITY_PANELS
    from msdata.session import MOUNTING_ESTIMATE

    p = target.resolve()
    opts = {"columns": str(columns.resolve())} if columns is not None else {}
    streams = _load(p, columns, opts)
    taken, skipped = _sources(streams, topic)
    several = len(streams) > 1
    entries = []
    for k, (s, quantities) in enumerate(taken):
        entry: dict[str, Any] = {"sensor": "imu", "file": str(p)}
        if several:
            entry["stream"] = s.name
        if k:
            entry["quantities"] = quantities
        entries.append(entry)
    origin = {panel: s.name for s, qs in taken for q in qs for panel in QUANTITY_PANELS[q]} if several else {}
    ident = re.sub(r"[^0-9A-Za-z_-]+", "-", p.stem).strip("-") or "drive"
    sensor: dict[str, Any] = {"id": "imu", "kind": "vehicle_imu", "mounting": MOUNTING_ESTIMATE}
    if opts:
        sensor.update(format="columns", options=opts)
    manifest = {
        "schema": 1,
        "session": {"name": ident},
        "sensors": [sensor],
        "participants": [{"id": "unknown"}],
        "drives": [
            {
                "id": ident,
                "condition": "unknown",
                "runs": list(range(1, 100)),
                "driver": "unknown",
                "vehicle_imu": entries if len(entries) > 1 else entries[0],
            }
        ],
    }
    return manifest, origin, {q for _, qs in taken for q in qs}, skipped


def _session_of(target: Path, drive: str | None) -> Any:
    """The session of a folder (or a manifest). A manifest whose participants are not filled in yet
    (``msdata init``) still plots its drives."""
    from msdata.errors import ManifestError
    from msdata.session import MANIFEST_NAME, load_session
    from msdata.template import one_drive_session

    manifest = target / MANIFEST_NAME if target.is_dir() else target
    try:
        return load_session(manifest)
    except ManifestError as err:
        from msdata.io import toml_loads

        try:
            data = toml_loads(manifest.read_text(encoding="utf-8"))
        except ValueError:  # not TOML (or not UTF-8): load_session's error says so
            raise err from None
        ids = [str(d.get("id")) for d in data.get("drives", []) if isinstance(d, dict)]
        try:
            return one_drive_session(data, manifest.parent, drive or ids[0])
        except (ManifestError, IndexError):
            pass
        raise


def _is_session(target: Path) -> bool:
    from msdata.session import MANIFEST_NAME

    manifest = target / MANIFEST_NAME if target.is_dir() else target
    return manifest.suffix == ".toml" and manifest.is_file()


def _panel_names(panels: str | None) -> list[str] | None:
    """The panels of ``--panels`` (names compared without case, spaces, ``_`` or ``-``), in page order."""
    from msdata.report import PANELS

    if panels is None:
        return None

    def key(s: str) -> str:
        return re.sub(r"[\s_-]+", "", s.lower())

    known = {key(p): p for p in PANELS}
    asked = [n for n in (x.strip() for x in panels.split(",")) if n]
    unknown = [n for n in asked if key(n) not in known]
    if unknown or not asked:
        raise _fail(
            f"--panels: unknown panel {', '.join(map(repr, unknown)) or '(none given)'}: "
            f"expected names among {', '.join(PANELS)} (comma separated, e.g. --panels a_y,yaw_rate)"
        )
    chosen = {known[key(n)] for n in asked}
    return [p for p in PANELS if p in chosen]


def _overview(target: Path, topic: str | None, drive: str | None, columns: Path | None) -> tuple[Any, ...]:
    """(overview, title, origin of each panel, quantities or None, notes) of the target."""
    from msdata.errors import MsdataError
    from msdata.pipeline.overview import overview_drive
    from msdata.session import parse_manifest

    origin: dict[str, str] = {}
    notes: list[str] = []
    quantities: set[str] | None = None
    try:
        if _is_session(target):
            session = _session_of(target, drive)
            if columns is not None:
                raise _fail("--columns is for a recording file; a session's manifest gives its column maps")
        else:
            manifest, origin, quantities, notes = _recording_manifest(target, topic, columns)
            session = parse_manifest(manifest, target.parent)
        drives = list(session.drives)
        did = drive if drive is not None else drives[0]
        if did not in drives:
            raise _fail(f"no drive {did!r} in {target}: expected one of {', '.join(drives)}")
        ov = overview_drive(session, did)
    except MsdataError as err:
        raise _fail(str(err)) from err
    except OSError as err:
        raise _fail(f"{err.filename or ''}: {err.strerror or err}") from err
    what = f"{target.name}" if not _is_session(target) else f"drive {did} of {session.name}"
    return ov, what, origin, quantities, notes


@app.command("plot")
def plot_cmd(
    target: Annotated[
        Path, typer.Argument(help="A recording file (or ROS2 bag folder), or a session folder.")
    ],
    drive: Annotated[
        str | None, typer.Option("--drive", "-d", help="Drive of a session (default: its first drive).")
    ] = None,
    out: Annotated[
        Path | None, typer.Option("--out", "-o", help="Figure file, .png or .pdf (default: <name>.png here).")
    ] = None,
    topic: Annotated[
        str | None,
        typer.Option("--topic", "-t", help="Plot this stream alone (default: every stream of the file)."),
    ] = None,
    columns: Annotated[
        Path | None, typer.Option("--columns", help="Column-map TOML of a generic CSV recording.")
    ] = None,
    panels: Annotated[
        str | None,
        typer.Option(
            "--panels", help="Panels to draw, comma separated: a_y,yaw_rate,speed,vehicle_roll,head_roll."
        ),
    ] = None,
) -> None:
    """Plot a recording over time with its runs and still periods, to choose or check windows.

    Panels: a_y, yaw rate, speed (where present), vehicle roll and head roll, the runs the
    pipeline cuts shaded orange and the still periods grey; the panels that cannot be drawn are
    listed with the reason, on the figure and here.

    A recording is read as the vehicle IMU of a one-drive session and its runs are detected
    automatically; with several streams (a SensorLog CSV) each quantity comes from the first stream
    that gives it, the panel labelled with the stream. A session folder's drive is cut as its manifest
    says. The caption lists every run window in seconds.
    """
    if out is not None and out.suffix.lower() not in (".png", ".pdf"):
        raise _fail(f"--out must end in .png or .pdf, found {out.name!r}")
    chosen = _panel_names(panels)
    from msdata.report import missing_reasons

    ov, what, origin, quantities, notes = _overview(target, topic, drive, columns)
    reasons = missing_reasons(ov, quantities)
    path = out if out is not None else Path.cwd() / f"{ov.drive}.png"
    _write(path, ov, f"{what}: vehicle signals, runs and still periods", chosen, origin, reasons)
    for run, a, b in ov.runs:
        typer.echo(f"  run {run}: {a:.2f} - {b:.2f} s")
    for a, b in ov.stills:
        typer.echo(f"  still: {a:.2f} - {b:.2f} s")
    if quantities is not None and not ov.runs:
        typer.echo("  no run detected", err=True)
    _say_missing(ov, reasons, chosen, notes, single=quantities is not None)


def _write(
    path: Path,
    ov: Any,
    title: str,
    chosen: list[str] | None,
    origin: dict[str, str],
    reasons: dict[str, str],
) -> None:
    """The figure written to ``path`` (atomically), then its path printed."""
    from msdata.report import write_recording_figure

    try:
        write_recording_figure(
            path, ov.signals, ov.runs, ov.stills, title=title, panels=chosen, origin=origin, reasons=reasons
        )
    except OSError as err:
        raise _fail(f"{err.filename or path}: {err.strerror or err}") from err
    typer.echo(f"{path}")


def _say_missing(
    ov: Any, reasons: dict[str, str], chosen: list[str] | None, notes: list[str], *, single: bool
) -> None:
    """The panels left out and why, the streams not drawn, and the findings that may say more."""
    for note in notes:
        typer.echo(f"  {note}", err=True)
    shown = {p: why for p, why in reasons.items() if chosen is None or p in chosen}
    for panel, why in shown.items():
        typer.echo(f"  not drawn: {panel}: {why}", err=True)
    if not shown:
        return
    from msdata.report import QUIET_FOR_A_RECORDING

    seen: set[str] = set()
    for f in ov.findings:
        loud = f.severity in ("critical", "error", "warning") and not (
            single and f.code in QUIET_FOR_A_RECORDING
        )
        if loud and f.code not in seen:
            seen.add(f.code)
            typer.echo(f"  {f.severity} {f.code}: {f.message}", err=True)
