"""A session manifest proposed from the recordings in a folder (``msdata init``), and the one-drive
manifest of a single recording (``msdata plot FILE``).

Every file is read with :mod:`msdata.io` (format sniffed from the content), every stream classified by
what it holds and what it is called: acceleration and angular rate without a head-like name → the
vehicle IMU; an orientation → a head orientation sensor; acceleration alone → a head accelerometer;
"driver" / "passenger" in the file or stream name → the role. Each sub-folder is proposed as a drive
(its name split into a participant-like and a condition-like part). The manifest says which choices
were guessed (``# CONFIRM``) and leaves the participants to fill in (``# FILL IN``).
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tomlkit
from tomlkit.container import Container
from tomlkit.items import AoT, Item, Table
from tomlkit.toml_document import TOMLDocument

__all__ = [
    "Recording",
    "detect_run_counts",
    "one_drive_session",
    "propose_manifest",
    "scan_folder",
    "single_file_manifest",
]

HEAD_WORDS = ("head", "ic3", "intersense", "cap", "helmet", "waa")
VEHICLE_WORDS = ("vehicle", "car", "mtig", "xsens", "chassis", "body")
CONDITION_WORDS = (
    "mild",
    "hard",
    "easy",
    "soft",
    "slow",
    "fast",
    "low",
    "high",
    "calm",
    "rough",
    "wet",
    "dry",
)
SKIP_SUFFIXES = (".columns.toml", ".toml", ".md", ".txt.bak", ".json", ".pdf", ".png")
PLACEHOLDER = "?"


@dataclass
class Recording:
    """One stream of one file, and what it is proposed to be.

    Attributes
    ----------
    file
        Path relative to the folder scanned (POSIX).
    format
        The reader that recognised it.
    stream
        Its name inside the file (a topic), ``None`` when the file holds one stream.
    quantities, reference_frame, sensor_axes, rate_hz
        What the reader found.
    kind, role
        Proposed ``vehicle_imu`` / ``head_orientation`` / ``head_acc`` (``None``: not usable), and
        ``driver`` / ``passenger`` (``None``: not said by the names).
    """

    file: str
    format: str
    stream: str | None
    quantities: tuple[str, ...]
    reference_frame: str
    sensor_axes: str
    rate_hz: float
    kind: str | None = None
    role: str | None = None
    notes: list[str] = field(default_factory=list)

    @property
    def text(self) -> str:
        return f"{self.file} {self.stream or ''}".lower()


def _kind(q: Sequence[str], text: str) -> str | None:
    headish = any(w in text for w in HEAD_WORDS) or any(w in text for w in ("driver", "passenger"))
    vehicleish = any(w in text for w in VEHICLE_WORDS)
    if "acc" in q and "gyr" in q and (vehicleish or not headish):
        return "vehicle_imu"
    if "orientation" in q:
        return "head_orientation"
    if "acc" in q:
        return "head_acc"
    return None


def _role(text: str) -> str | None:
    if re.search(r"passenger|pass\b|_pas\b|rider", text):
        return "passenger"
    if re.search(r"driver|drv\b", text):
        return "driver"
    return None


def _candidates(root: Path) -> list[Path]:
    out = []
    for p in sorted(root.rglob("*")):
        rel = p.relative_to(root)
        if any(part.startswith(".") for part in rel.parts) or p.name.endswith(SKIP_SUFFIXES):
            continue
        bag = p.is_dir() and (p / "metadata.yaml").is_file()  # a ROS2 bag folder
        in_bag = any((q / "metadata.yaml").is_file() for q in p.parents if q == root or root in q.parents)
        if bag or (p.is_file() and not in_bag):
            out.append(p)
    return out


def scan_folder(root: str | Path) -> tuple[list[Recording], list[str]]:
    """Every stream of every recording under ``root`` with its proposed kind and role, and the files
    that no reader recognised (with the reason)."""
    import msdata
    from msdata.errors import MsdataError
    from msdata.io import sniff

    base = Path(root)
    recs: list[Recording] = []
    skipped: list[str] = []
    for p in _candidates(base):
        try:
            readers = sniff(p)
            streams = msdata.load(p)
        except (MsdataError, OSError, ValueError) as err:
            skipped.append(f"{p.relative_to(base).as_posix()}: {' '.join(str(err).split())[:160]}")
            continue
        for s in streams:
            rec = Recording(
                file=p.relative_to(base).as_posix(),
                format=readers[0] if len(readers) == 1 else str(s.format),
                stream=s.name if len(streams) > 1 else None,
                quantities=tuple(s.quantities),
                reference_frame=str(s.reference_frame),
                sensor_axes=str(s.sensor_axes),
                rate_hz=float(s.rate_hz),
            )
            rec.kind, rec.role = _kind(rec.quantities, rec.text), _role(rec.text)
            recs.append(rec)
    return recs, skipped


def _ident(text: str) -> str:
    return re.sub(r"[^0-9A-Za-z]+", "_", text).strip("_").lower() or "sensor"


def _sensor_id(rec: Recording) -> str:
    stem = Path(rec.file).name.split(".")[0]
    return _ident(f"{stem}_{rec.stream}" if rec.stream else stem)


def _drive_of(rec: Recording) -> str:
    parent = Path(rec.file).parent.as_posix()
    return parent if parent != "." else "drive"


def _condition(drive: str) -> tuple[str, bool]:
    parts = re.split(r"[-_ /]+", drive.lower())
    for w in parts:
        if w in CONDITION_WORDS:
            return w, True
    return "unknown", False


@dataclass
class _Drive:
    id: str
    vehicle: Recording | None = None
    heads: dict[tuple[str, str], Recording] = field(default_factory=dict)  # (kind, role) → recording
    notes: list[str] = field(default_factory=list)


def _assign(recs: Iterable[Recording]) -> list[_Drive]:
    drives: dict[str, _Drive] = {}
    for rec in recs:
        d = drives.setdefault(_drive_of(rec), _Drive(_drive_of(rec)))
        if rec.kind == "vehicle_imu" and d.vehicle is None:
            d.vehicle = rec
        elif rec.kind in ("head_orientation", "head_acc"):
            role = rec.role
            if role is None or (rec.kind, role) in d.heads:
                free = [r for r in ("driver", "passenger") if (rec.kind, r) not in d.heads]
                if not free:
                    d.notes.append(f"{rec.file} {rec.stream or ''}: not used (both roles taken)".strip())
                    continue
                rec.notes.append(f"role {free[0]} guessed (the names do not say)")
                role = free[0]
            d.heads[(rec.kind, role)] = rec
        elif rec.kind == "vehicle_imu":
            d.notes.append(f"{rec.file} {rec.stream or ''}: a second vehicle IMU, not used".strip())
    return [drives[k] for k in sorted(drives)]


COMMENT_COLUMN = 34
"""The column the comments after a manifest line start at (``key = value`` padded to it, then ``# ...``)."""


def _aside(text: str) -> str:
    """``text`` fit for a TOML comment: a control character (a newline in a file name would end the
    comment) written as its escape."""
    return re.sub(r"[\x00-\x08\x0a-\x1f\x7f]", lambda m: m.group().encode("unicode_escape").decode(), text)


def _noted(item: Item, code: str, comment: str) -> Item:
    """``item`` (the line ``code``) with ``comment`` after it in :data:`COMMENT_COLUMN`."""
    item.comment(_aside(comment))
    item.trivia.comment_ws = " " * (max(COMMENT_COLUMN - len(code), 0) + 1)
    return item


def _set(table: Table | TOMLDocument, key: str, value: Any, comment: str | None = None) -> None:
    """``key = value`` in ``table`` (tomlkit writes the value, strings escaped), with its comment."""
    item = tomlkit.item(value)
    table.add(key, item if comment is None else _noted(item, f"{key} = {item.as_string()}", comment))


def _remark(table: Table | TOMLDocument, text: str, comment: str | None = None) -> None:
    """A comment line ``# text`` (with its own comment in the column: a line to uncomment)."""
    line = (
        _aside(text)
        if comment is None
        else f"{'# ' + _aside(text):<{COMMENT_COLUMN}} # {_aside(comment)}"[2:]
    )
    table.add(tomlkit.comment(line))


def _blank(table: Table | TOMLDocument) -> None:
    table.add(tomlkit.nl())


def _lines(table: Table, lines: Sequence[str]) -> None:
    """Comment lines (``""``: a blank line)."""
    for line in lines:
        _blank(table) if line == "" else _remark(table, line)


def _clock(rec: Recording, same_file_as_vehicle: bool) -> tuple[Any, str]:
    """The ``clock`` of a sensor and the comment saying why."""
    if rec.kind == "vehicle_imu":
        return "shared", "the vehicle IMU is the reference timeline"
    if same_file_as_vehicle:
        return "shared", "CONFIRM: recorded with the vehicle IMU, same clock"
    xcorr = tomlkit.inline_table()
    xcorr.add(tomlkit.ws(" "))  # written as { key = value, ... }
    signal = "yaw_rate" if rec.kind == "head_orientation" else "acc"
    xcorr.update({"method": "xcorr", "signal": signal, "initial": "start", "max_lag_s": 5.0})
    xcorr.add(tomlkit.ws(" "))
    return xcorr, "CONFIRM: own logger, aligned by cross-correlation"


@dataclass
class _Block:
    """A table of an array of tables and the comment lines written above its header."""

    heading: list[str]
    table: Table


def _sensor_block(rec: Recording, sid: str, same_file_as_vehicle: bool) -> _Block:
    t = tomlkit.table()
    _set(t, "id", sid)
    _set(t, "kind", rec.kind, "CONFIRM: what this sensor is")
    _set(t, "format", rec.format, "sniffed from the content")
    if rec.reference_frame == "unknown" and "orientation" in rec.quantities:
        _set(t, "reference_frame", "ENU", "CONFIRM: the reader does not say (ENU, NED, ...)")
    if rec.sensor_axes == "unknown":
        _set(t, "sensor_axes", "FLU", "CONFIRM: the reader does not say (FLU, FRD, ...)")
    _set(t, "mounting", "estimate", "CONFIRM: estimated from the still periods, or give a rotation")
    _set(t, "clock", *_clock(rec, same_file_as_vehicle))
    _blank(t)
    heading = (
        f"{rec.file}{' [' + rec.stream + ']' if rec.stream else ''}: {', '.join(rec.quantities)}, "
        f"{rec.rate_hz:.4g} Hz measured, reference {rec.reference_frame}, axes {rec.sensor_axes}"
    )
    return _Block([heading], t)


def _entry(rec: Recording, sid: str) -> Table:
    t = tomlkit.table()
    _set(t, "sensor", sid)
    _set(t, "file", rec.file)
    if rec.stream:
        _set(t, "stream", rec.stream)
    for n in rec.notes:
        _remark(t, f"CONFIRM: {n}")
    _blank(t)
    return t


def propose_manifest(root: str | Path, *, runs: dict[str, int] | None = None, name: str | None = None) -> str:
    """A commented ``session.toml`` for the recordings under ``root``.

    ``runs`` gives the number of runs detected per drive id (else 3, marked to confirm). The
    participants are left to fill in: one ``[[participants]]`` table per person, and the ``driver`` /
    ``passenger`` of each drive (``"?"`` until then, which ``msdata run`` rejects with a clear error).
    Written with tomlkit: every string escaped, the comments kept.
    """
    base = Path(root)
    recs, skipped = scan_folder(base)
    doc = tomlkit.document()
    tail = _header(doc, name or base.resolve().name, skipped, [r for r in recs if not r.kind])
    sensors: dict[str, _Block] = {}
    owners: dict[str, tuple[str, str | None]] = {}
    drives: list[_Block] = []
    for d in _assign(r for r in recs if r.kind):
        if d.vehicle is None:
            _remark(tail, f"drive folder {d.id!r}: no vehicle IMU found, left out")
            continue
        vid = _unique_id(d.vehicle, owners)
        sensors.setdefault(vid, _sensor_block(d.vehicle, vid, False))
        drives.append(_drive_block(d, vid, sensors, owners, (runs or {}).get(_ident_drive(d.id))))
    _blank(tail)
    _remark(tail, "---- sensors: one table per device (shared by the drives that use it)")
    _blank(tail)
    tail = _tables(doc, "sensors", list(sensors.values()), tail)
    _lines(tail, [*_participants_help(), "---- drives: one per recording folder", ""])
    _tables(doc, "drives", drives, tail)
    _own_blank_lines(doc)
    return tomlkit.dumps(doc).rstrip() + "\n"


def _tables(doc: TOMLDocument, key: str, blocks: list[_Block], tail: Table) -> Table:
    """The array of tables ``key`` of ``blocks`` in ``doc``, each block's heading written at the end of
    the table before it (``tail`` for the first), where a TOML reader reads comments above a header;
    returns the last table."""
    if not blocks:
        return tail
    aot = tomlkit.aot()
    for b in blocks:
        _lines(tail, b.heading)
        aot.append(b.table)
        tail = b.table
    doc.add(key, aot)
    return tail


def _own_blank_lines(container: Container) -> None:
    """Take out the blank lines tomlkit puts before a table header (as a table's indent, differently
    from one version to another): the manifest's blank lines are its own (:func:`_blank`)."""
    for _, item in container.body:
        tables = item.body if isinstance(item, AoT) else [item] if isinstance(item, Table) else []
        for t in tables:
            t.trivia.indent = ""
            _own_blank_lines(t.value)


def _ident_drive(folder: str) -> str:
    """A drive id from its folder: the last part of the path (``raw/P01-mild`` → ``P01-mild``)."""
    last = folder.rstrip("/").split("/")[-1]
    return re.sub(r"[^0-9A-Za-z_-]+", "-", last).strip("-") or "drive"


def _unique_id(rec: Recording, owners: dict[str, tuple[str, str | None]]) -> str:
    """The sensor id of ``rec``: its file stem (and topic), with the format appended when another
    kind of device already has that id."""
    sid, key = _sensor_id(rec), (f"{rec.format}/{rec.kind}", rec.role)
    if owners.setdefault(sid, key) != key:
        sid = f"{sid}_{_ident(rec.format)}"
        owners.setdefault(sid, key)
    return sid


def _drive_block(
    d: _Drive,
    vid: str,
    sensors: dict[str, _Block],
    owners: dict[str, tuple[str, str | None]],
    n_runs: int | None,
) -> _Block:
    assert d.vehicle is not None
    cond, sure = _condition(d.id)
    runs = n_runs if n_runs else 3
    t = tomlkit.table()
    _set(t, "id", _ident_drive(d.id))
    _set(t, "condition", cond, "CONFIRM: from the folder name" if sure else "FILL IN: the condition")
    _set(
        t,
        "runs",
        list(range(1, runs + 1)),
        f"CONFIRM: {runs} run{'' if runs == 1 else 's'} detected (msdata plot shows them)"
        if n_runs
        else "FILL IN: the run numbers this recording holds",
    )
    _set(t, "driver", PLACEHOLDER, "FILL IN: the participant who drove")
    if "passenger" in {r for _, r in d.heads}:
        _set(t, "passenger", PLACEHOLDER, "FILL IN: the participant who rode")
    else:
        _remark(t, f'passenger = "{PLACEHOLDER}"', "FILL IN if someone rode (no passenger sensor found)")
    for n in d.notes:
        _remark(t, f"note: {n}")
    _blank(t)
    t.add("vehicle_imu", _entry(d.vehicle, vid))
    heads: dict[str, Table] = {}
    for (kind, role), rec in sorted(d.heads.items()):
        sid = _unique_id(rec, owners)
        sensors.setdefault(sid, _sensor_block(rec, sid, rec.file == d.vehicle.file))
        if kind not in heads:
            heads[kind] = tomlkit.table(is_super_table=True)
            t.add(kind, heads[kind])
        heads[kind].add(role, _entry(rec, sid))
    return _Block([], t)


def _header(doc: TOMLDocument, name: str, skipped: Sequence[str], unused: Sequence[Recording]) -> Table:
    """The manifest's opening comments, ``schema``, ``[session]`` and ``[analysis]`` in ``doc``; returns
    the ``[analysis]`` table (the comments after it are written at its end)."""
    for line in (
        "session.toml proposed by `msdata init` from the recordings in this folder.",
        "Every guessed choice is marked CONFIRM; what only you know is marked FILL IN (the",
        "participants, who drove and rode each drive). `msdata plot <file or folder> --drive ID` shows a",
        "recording with the runs and still periods the pipeline finds. Reference: docs/session.md.",
    ):
        _remark(doc, line)
    _blank(doc)
    _set(doc, "schema", 1)
    _blank(doc)
    session = tomlkit.table()
    _set(session, "name", _ident_drive(name), "CONFIRM: the session name")
    _remark(session, "date = 2024-01-31", "FILL IN (optional)")
    _blank(session)
    doc.add("session", session)
    analysis = tomlkit.table()
    _noted(analysis, "[analysis]", "all optional; the defaults are the paper's")
    _remark(analysis, 'params = ["wada2018", "wada2018_driver"]')
    _remark(analysis, 'msi_quantity = "drive_peak"')
    for s in skipped:
        _remark(analysis, f"not read: {s}")
    for r in unused:
        _remark(
            analysis,
            f"not used: {r.file} {r.stream or ''} ({', '.join(r.quantities) or 'no IMU data'})".rstrip(),
        )
    doc.add("analysis", analysis)
    return analysis


def _participants_help() -> list[str]:
    return [
        "---- participants: FILL IN one table per person, e.g.",
        "[[participants]]",
        'id = "P01"',
        "age = 23",
        "",
    ]


def single_file_manifest(
    path: str | Path, *, stream: str | None = None, max_runs: int = 99
) -> dict[str, Any]:
    """A one-drive manifest (as :func:`msdata.session.parse_manifest` takes it) for one recording, its
    stream (``stream``, else the first with acceleration) as the vehicle IMU, runs detected
    automatically (up to ``max_runs``)."""
    import msdata
    from msdata.io import sniff

    p = Path(path).resolve()
    readers = sniff(p)
    streams = msdata.load(p)
    chosen = next((s for s in streams if stream in (None, s.name) and s.acc is not None), None)
    if chosen is None:
        from msdata.errors import ParameterError, describe

        raise ParameterError(
            describe(
                "no stream with acceleration to plot",
                file=p,
                field="stream",
                expected="a vehicle IMU stream (acc)" + (f" named {stream!r}" if stream else ""),
                found=", ".join(f"{s.name} ({', '.join(s.quantities)})" for s in streams) or "no stream",
            )
        )
    entry: dict[str, Any] = {"sensor": "imu", "file": str(p)}
    if len(streams) > 1:
        entry["stream"] = chosen.name
    return {
        "schema": 1,
        "session": {"name": _ident_drive(p.stem)},
        "sensors": [
            {
                "id": "imu",
                "kind": "vehicle_imu",
                "mounting": "estimate",  # up from the still periods, forward from the accelerations
                **({"format": readers[0]} if len(readers) == 1 else {}),
            }
        ],
        "participants": [{"id": "unknown"}],
        "drives": [
            {
                "id": _ident_drive(p.stem),
                "condition": "unknown",
                "runs": list(range(1, max_runs + 1)),
                "driver": "unknown",
                "vehicle_imu": entry,
            }
        ],
    }


def one_drive_session(
    data: dict[str, Any], root: str | Path, drive_id: str, *, all_runs: bool = False
) -> Any:
    """The :class:`~msdata.session.Session` of one drive of a manifest (as a dict) whose participants may
    not be filled in yet: stand-in participants for its roles; with ``all_runs`` room for every run it
    may hold (1–99), so that every run the pipeline detects is kept."""
    from msdata.errors import ParameterError
    from msdata.session import parse_manifest

    drives = [d for d in data.get("drives", []) if isinstance(d, dict) and d.get("id") == drive_id]
    if not drives:
        raise ParameterError(f"no drive {drive_id!r} in the manifest")
    d = dict(drives[0])
    if all_runs:
        d["runs"] = list(range(1, 100))
    people = []
    for role in ("driver", "passenger"):
        if role in d:
            d[role] = f"stand_in_{role}"
            people.append({"id": f"stand_in_{role}"})
    return parse_manifest({**data, "drives": [d], "participants": people}, root)


def detect_run_counts(root: str | Path, manifest_text: str) -> dict[str, int]:
    """How many runs the pipeline finds in each drive of a proposed manifest (its runs and still
    periods stages, :func:`msdata.pipeline.overview.overview_drive`); drives it cannot read are left out."""
    import tomllib

    from msdata.errors import MsdataError
    from msdata.pipeline.overview import overview_drive

    data = tomllib.loads(manifest_text)
    counts = {}
    for d in data.get("drives", []):
        try:
            session = one_drive_session(data, root, str(d["id"]), all_runs=True)
            counts[str(d["id"])] = len(overview_drive(session, str(d["id"])).runs)
        except MsdataError:
            continue
    return {k: v for k, v in counts.items() if v}
