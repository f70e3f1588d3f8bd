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

import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tomlkit
from tomlkit.container import Container
from tomlkit.items import AoT, Item, Table
from tomlkit.toml_document import TOMLDocument

from msdata.session import MOUNTING_ESTIMATE
from msdata.template.layouts import DOCS, Guess, guess_layout

__all__ = [
    "Recording",
    "detect_run_counts",
    "has_vehicle",
    "no_vehicle_message",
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
HEAD_KINDS = ("head_orientation", "head_acc")
HEAD_SOURCES = ("acc", "gyr", "orientation")
"""The per-sensor files (:mod:`msdata.template.layouts` sources) that together make a head sensor."""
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
    guess
        The layout guessed from the header (:mod:`msdata.template.layouts`) for a file no reader
        recognised on its own (``None``: read as it is).
    group
        One of several streams of one file that are one device's sources (a SensorLog CSV).
    entry, sensor_keys
        The drive entry's further keys (``quantities``, ``clock``) and the sensor's (``vector_frame``,
        ...) with the reason, set when the drive's sources are chosen.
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
    guess: Guess | None = None
    group: bool = False
    entry: dict[str, Any] = field(default_factory=dict)
    sensor_keys: dict[str, tuple[Any, str]] = field(default_factory=dict)

    @property
    def text(self) -> str:
        return f"{self.file} {self.stream or ''}".lower()


def _headish(text: str) -> bool:
    """The name says head (or a role) and not vehicle."""
    head = any(w in text for w in HEAD_WORDS) or any(w in text for w in ("driver", "passenger"))
    return head and not any(w in text for w in VEHICLE_WORDS)


def _kind(q: Sequence[str], text: str) -> str | None:
    if "acc" in q and "gyr" in q and not _headish(text):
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


def _is_output(folder: Path) -> bool:
    """A folder written by ``msdata run`` (its marker file): never scanned."""
    from msdata.fileio import MARKER

    return (folder / MARKER).is_file()


def _candidates(root: Path) -> list[Path]:
    out = []
    for p in sorted(root.rglob("*")):
        rel = p.relative_to(root)
        if any(part.startswith(".") for part in rel.parts) or p.name.endswith(SKIP_SUFFIXES):
            continue
        if any(_is_output(q) for q in (p, *p.parents) if q == root or root in q.parents):
            continue
        bag = p.is_dir() and (p / "metadata.yaml").is_file()  # a ROS2 bag folder
        in_bag = any((q / "metadata.yaml").is_file() for q in p.parents if q == root or root in q.parents)
        if bag or (p.is_file() and not in_bag):
            out.append(p)
    return out


def _guessed(p: Path, base: Path, err: Exception) -> tuple[list[Recording], str | None]:
    """The recording of a file no reader recognised, read with the layout guessed from its header; or
    the reason it was not read."""
    import msdata
    from msdata.errors import MsdataError, UnknownFormatError

    rel = p.relative_to(base).as_posix()
    why = " ".join(str(err).split())
    guess = guess_layout(p) if p.is_file() else None
    if guess is None and isinstance(err, UnknownFormatError):
        why = "no reader recognises it and its columns fit no phone or CAN layout"
    if guess is None:
        return [], f"{rel}: {why[:160]} (a column map: {DOCS['columns']})"
    if guess.source in ("linear", "gravity"):
        why = f"{guess.reasons['source']}: not specific force ({DOCS['layouts']})"
        return [Recording(rel, "columns", None, (), "unknown", "unknown", math.nan, notes=[why])], None
    try:
        streams = msdata.load(p, format="columns", **guess.options)
    except (MsdataError, OSError, ValueError) as err2:
        text = " ".join(str(err2).split())[:160]
        return [], f"{rel}: read as a {guess.source} file, the guessed column map failed: {text}"
    s = streams[0]
    rec = _recording(rel, "columns", None, s)
    rec.guess, rec.kind = guess, "vehicle_imu"
    if guess.source in HEAD_SOURCES and _headish(rec.text):
        rec.kind, rec.role = "head_orientation", _role(rec.text)  # one of a head phone's files
    if guess.source == "can":
        rec.sensor_keys["mounting"] = ("identity", "CONFIRM: a CAN export's axes are the vehicle's")
    return [rec], None


def _utf8(name: str) -> bool:
    """Whether a file name (as :func:`os.fsdecode` gives it) is valid UTF-8: a name that is not holds
    surrogate escapes, which a TOML manifest (UTF-8 text) cannot hold."""
    try:
        name.encode("utf-8")
    except UnicodeEncodeError:
        return False
    return True


def _not_utf8(rel: str) -> str:
    """Why a file whose name is not valid UTF-8 is not read (its name as Python shows it: the bytes
    that are not UTF-8 as ``\\udcXX`` escapes)."""
    return (
        f"{rel!r}: its name is not valid UTF-8, which a session.toml (UTF-8 text) cannot name: "
        "rename it to a UTF-8 name and run msdata init again to use it"
    )


def _recording(rel: str, fmt: str, stream: str | None, s: Any) -> Recording:
    return Recording(
        file=rel,
        format=fmt,
        stream=stream,
        quantities=tuple(s.quantities),
        reference_frame=str(s.reference_frame),
        sensor_axes=str(s.sensor_axes),
        rate_hz=float(s.rate_hz),
    )


def scan_folder(root: str | Path) -> tuple[list[Recording], list[str]]:
    """Every stream of every recording under ``root`` with its proposed kind and role, and the files
    that no reader recognised or whose name is not valid UTF-8 (a TOML manifest cannot name it), with
    the reason. A CSV no reader recognises is read with a layout guessed from its header
    (:func:`msdata.template.layouts.guess_layout`); the streams of one file that together hold acc and
    gyr (a SensorLog CSV) are one vehicle IMU's sources. Folders written by ``msdata run`` are
    skipped."""
    import msdata
    from msdata.errors import MsdataError
    from msdata.io import sniff

    base = Path(root)
    recs: list[Recording] = []
    skipped: list[str] = []
    for p in _candidates(base):
        if not _utf8(rel := p.relative_to(base).as_posix()):
            skipped.append(_not_utf8(rel))
            continue
        try:
            readers = sniff(p)
            streams = msdata.load(p)
        except (MsdataError, OSError, ValueError) as err:
            found, why = _guessed(p, base, err)
            recs.extend(found)
            skipped.extend([why] if why else [])
            continue
        file_recs = []
        for s in streams:
            fmt = readers[0] if len(readers) == 1 else str(s.format)
            rec = _recording(rel, fmt, s.name if len(streams) > 1 else None, s)
            rec.kind, rec.role = _kind(rec.quantities, rec.text), _role(rec.text)
            file_recs.append(rec)
        _group(file_recs)
        recs.extend(file_recs)
    return recs, skipped


def _group(recs: list[Recording]) -> None:
    """The streams of one file as one vehicle IMU's sources when together (not one alone) they hold
    acc and gyr and no name says head."""
    union = {q for r in recs for q in r.quantities}
    if len(recs) < 2 or not {"acc", "gyr"} <= union or any(r.kind == "vehicle_imu" for r in recs):
        return
    if _kind(("acc", "gyr"), recs[0].file.lower()) != "vehicle_imu":
        return
    for r in recs:
        if {"acc", "gyr", "orientation"} & set(r.quantities):
            r.kind, r.group = "vehicle_imu", True


def has_vehicle(recs: Sequence[Recording]) -> bool:
    """Whether some drive of ``recs`` (from :func:`scan_folder`) gets a vehicle IMU."""
    return any(d.vehicle for d in _assign(r for r in recs if r.kind))


def no_vehicle_message(folder: Path, recs: Sequence[Recording], skipped: Sequence[str]) -> str:
    """Why no vehicle IMU was found under ``folder``: what each file holds, and where to read on."""
    lines = [f"msdata: {folder}: no vehicle IMU recording found"]
    for r in recs:
        what = "; ".join(r.notes) or _src(r) or "no IMU data"
        lines.append(
            f"  {' '.join(filter(None, (r.file, r.stream)))}: {what} (taken as {r.kind or 'unused'})"
        )
    lines += [f"  not read: {s}" for s in skipped] or ([] if recs else ["  no readable recording"])
    lines += [
        "a vehicle IMU needs acceleration and angular rate (one file, the streams of one file, or one file",
        f"per sensor) or a CAN export's accelerations: {DOCS['layouts']};",
        f"example manifests: {DOCS['sources']}",
    ]
    return "\n".join(lines)


def _ident(text: str) -> str:
    return re.sub(r"[^0-9A-Za-z]+", "_", text).strip("_").lower() or "sensor"


def _sensor_id(rec: Recording) -> str:
    stem = Path(rec.file).name.split(".")[0]
    if rec.kind in HEAD_KINDS and rec.guess is not None:  # a head phone's file: Gyroscope of driver_head
        stem = f"{Path(rec.file).parent.name}_{stem}"
    return _ident(f"{stem}_{rec.stream}" if rec.stream and not rec.group else stem)


def _drive_of(rec: Recording) -> str:
    """The drive folder of a recording: its folder, or the one above for a head recording in a folder
    named for the head (``trip/driver_head/Gyroscope.csv`` is of drive ``trip``)."""
    parent = Path(rec.file).parent
    if rec.kind in HEAD_KINDS and _headish(parent.name.lower()) and parent.parent.as_posix() != ".":
        parent = parent.parent
    return parent.as_posix() if parent.as_posix() != "." else "drive"


def _condition(drive: str) -> tuple[str, bool]:
    parts = re.split(r"[-_ /]+", drive.lower())
    for w in parts:
        if w in CONDITION_WORDS:
            return w, True
    return "unknown", False


@dataclass
class _Drive:
    id: str
    vehicle: list[Recording] = field(default_factory=list)  # the vehicle IMU's sources, first = timeline
    heads: dict[tuple[str, str], Recording] = field(default_factory=dict)  # (kind, role) → recording
    head_sources: dict[str, list[Recording]] = field(default_factory=dict)  # role → per-sensor files
    notes: list[str] = field(default_factory=list)


def _assign(recs: Iterable[Recording]) -> list[_Drive]:
    drives: dict[str, _Drive] = {}
    candidates: dict[str, list[Recording]] = {}
    per_sensor: dict[tuple[str, str | None], list[Recording]] = {}
    for rec in recs:
        d = drives.setdefault(_drive_of(rec), _Drive(_drive_of(rec)))
        if rec.kind == "vehicle_imu":
            candidates.setdefault(d.id, []).append(rec)
        elif rec.kind in HEAD_KINDS and rec.guess is not None:
            per_sensor.setdefault((d.id, rec.role), []).append(rec)
        elif rec.kind in HEAD_KINDS:
            _add_head(d, rec, [rec])
    for (did, _), files in per_sensor.items():
        _head_from_files(drives[did], files)
    for did, cands in candidates.items():
        drives[did].vehicle = _vehicle_sources(cands, drives[did].notes)
    return [drives[k] for k in sorted(drives)]


def _add_head(d: _Drive, rec: Recording, sources: list[Recording]) -> None:
    """``rec`` as the head sensor of its role (the first free role when the names do not say one);
    ``sources``: the files of a head phone's role (``rec`` first)."""
    role = rec.role
    if role is None or (rec.kind, role) in d.heads:
        free = [r for r in ("driver", "passenger") if (str(rec.kind), r) not in d.heads]
        if not free:
            d.notes.append(f"{rec.file} {rec.stream or ''}: not used (both roles taken)".strip())
            return
        rec.notes.append(f"role {free[0]} guessed (the names do not say)")
        role = free[0]
    d.heads[(str(rec.kind), role)] = rec
    if len(sources) > 1:
        d.head_sources[role] = sources


def _head_from_files(d: _Drive, files: list[Recording]) -> None:
    """A head phone's per-sensor files (acc, gyro, orientation) as the sources of one head role: the
    orientation file first when there is one, else the accelerometer (the load stage then estimates the
    orientation from acc + gyro, docs/importers.md "Orientation from acc + gyro")."""
    by_src: dict[str, Recording] = {}
    for r in files:
        if r.guess is not None:
            by_src.setdefault(r.guess.source, r)
    order = [q for q in ("orientation", "acc", "gyr") if q in by_src]
    if "orientation" not in by_src and not {"acc", "gyr"} <= set(by_src):
        d.notes.append(
            f"{', '.join(r.file for r in files)}: a head sensor needs an orientation or acc + gyro"
        )
        return
    sources = [by_src[q] for q in order]
    for r in files:
        if r not in sources:
            d.notes.append(f"{r.file}: a second {_src(r)} file of the head, not used")
    if sources[0].guess is not None and sources[0].guess.earth_axes:
        sources[0].notes.append(
            "gravity on z throughout: earth axes? a head sensor's vectors must be its own"
        )
    _add_head(d, sources[0], sources)


def _src(rec: Recording) -> str:
    """What a recording provides: its guessed layout's source, else its quantities."""
    return rec.guess.source if rec.guess else "+".join(rec.quantities)


def _vehicle_sources(cands: list[Recording], notes: list[str]) -> list[Recording]:
    """The vehicle IMU's sources among a drive's candidates: one stream with acc and gyr, else the
    streams of one file (a SensorLog CSV), else one file per sensor (acc, gyr, orientation), else a CAN
    export; then the further sources (a CAN export's or a location file's speed, a magnetometer)."""
    whole = [r for r in cands if r.guess is None and not r.group and {"acc", "gyr"} <= set(r.quantities)]
    files = [r.file for r in cands if r.group]
    by_src: dict[str, Recording] = {}
    for r in cands:
        if r.guess:
            by_src.setdefault(r.guess.source, r)
    if whole:
        first = [whole[0]]
    elif files:
        first = [r for r in cands if r.group and r.file == files[0]]
    elif "acc" in by_src and "gyr" in by_src:
        first = [by_src[q] for q in ("acc", "gyr", "orientation") if q in by_src]
        _earth_axes(first, by_src["acc"])
    elif "can" in by_src:
        first = [by_src["can"]]
        notes.append(f"the CAN export alone: no full gyroscope, the car taken as level ({DOCS['layouts']})")
    else:
        return []
    sources = first + _further(first, by_src, notes)
    _note_unused(cands, sources, notes)
    return sources


def _further(first: list[Recording], by_src: dict[str, Recording], notes: list[str]) -> list[Recording]:
    out = []
    can, loc, mag = (by_src.get(k) for k in ("can", "location", "mag"))
    if can and can.guess and can not in first and "speed" in (can.guess.options.get("extras") or {}):
        can.entry = {"quantities": ["speed"], "clock": _xcorr("a_y", 10.0, "start")}
        can.notes.append("its speed only, on its own clock found by cross-correlating a_y")
        out.append(can)
    if loc is not None and loc.guess is not None:
        loc.entry = {"quantities": list(loc.guess.options["extras"])}
        loc.notes.append("the phone's location: speed and course, on the phone's clock")
        out.append(loc)
    earth = any(k == "vector_frame" for r in first for k in r.sensor_keys)
    if mag is not None and mag.guess is not None and not earth and first[0].guess is not None:
        mag.entry = {"quantities": list(mag.guess.options["extras"])}
        mag.notes.append(f"steadies the yaw of the orientation estimated from acc + gyro ({DOCS['ahrs']})")
        out.append(mag)
    elif mag is not None:
        notes.append(f"{mag.file}: magnetometer not used (earth axes, or the file has an orientation)")
    return out


def _note_unused(cands: list[Recording], used: list[Recording], notes: list[str]) -> None:
    for r in cands:
        if (
            r not in used
            and r.kind == "vehicle_imu"
            and r.guess
            and r.guess.source not in ("can", "location", "mag")
        ):
            notes.append(f"{r.file}: a second {_src(r)} source, not used")
        elif r not in used and r.guess is None and not r.group:
            notes.append(f"{r.file} {r.stream or ''}: a second vehicle IMU, not used".strip())


def _earth_axes(sources: list[Recording], acc: Recording) -> None:
    """Per-sensor files whose gravity lies on z throughout: earth axes (ENU), marked to confirm; without
    an orientation file, each of them (whichever is listed first: the role's mounting is the first
    source's) with ``mounting = "identity"``."""
    if acc.guess is None or not acc.guess.earth_axes:
        return
    why = (
        f"CONFIRM: gravity on z throughout {acc.file}: earth axes (or a phone lying flat: remove) "
        f"({DOCS['layouts']})"
    )
    earth = [r for r in sources if {"acc", "gyr"} & set(r.quantities)]
    for r in earth:
        r.sensor_keys["vector_frame"] = ("earth", why)
        r.sensor_keys["reference_frame"] = (
            "ENU",
            "CONFIRM: the rotation vector's (ZUP: the game rotation vector's)",
        )
    if not any("orientation" in r.quantities for r in sources):
        why = "CONFIRM: earth-axis vectors are turned into the axes of a level car (heading from the data)"
        for r in earth:
            r.sensor_keys["mounting"] = ("identity", why)


def _xcorr(signal: str, max_lag_s: float, initial: str) -> Any:
    xcorr = tomlkit.inline_table()
    xcorr.add(tomlkit.ws(" "))  # written as { key = value, ... }
    xcorr.update({"method": "xcorr", "signal": signal, "initial": initial, "max_lag_s": max_lag_s})
    xcorr.add(tomlkit.ws(" "))
    return xcorr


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
    signal = "yaw_rate" if rec.kind == "head_orientation" else "acc"
    return _xcorr(signal, 5.0, "start"), "CONFIRM: own logger, aligned by cross-correlation"


@dataclass
class _Block:
    """A table of an array of tables and the comment lines written above its header."""

    heading: list[str]
    table: Table


def _sensor_block(recs: Sequence[Recording], sid: str, same_file_as_vehicle: bool) -> _Block:
    """The ``[[sensors]]`` table of a device (``recs``: its streams, the first describing it)."""
    rec = recs[0]
    t = tomlkit.table()
    _set(t, "id", sid)
    _set(t, "kind", rec.kind, "CONFIRM: what this sensor is")
    guessed = f"CONFIRM: the layout guessed from its header ({DOCS['columns']})"
    sniffed = "sniffed from the content" + (f": {len(recs)} streams ({DOCS['presets']})" if rec.group else "")
    _set(t, "format", rec.format, guessed if rec.guess else sniffed)
    keys = dict(rec.sensor_keys)
    if rec.reference_frame == "unknown" and "orientation" in rec.quantities:
        keys.setdefault("reference_frame", ("ENU", "CONFIRM: the reader does not say (ENU, NED, ...)"))
    if rec.sensor_axes == "unknown":
        keys.setdefault("sensor_axes", ("FLU", "CONFIRM: the reader does not say (FLU, FRD, ...)"))
    keys.setdefault(
        "mounting", (MOUNTING_ESTIMATE, "CONFIRM: estimated from the still periods, or give a rotation")
    )
    for key in ("reference_frame", "sensor_axes", "vector_frame", "mounting"):
        if key in keys:
            _set(t, key, *keys[key])
    _set(t, "clock", *_clock(rec, same_file_as_vehicle))
    if rec.guess is not None:
        t.add("options", _options(rec.guess))
    _blank(t)
    heading = [
        f"{r.file}{' [' + r.stream + ']' if r.stream else ''}: {', '.join(r.quantities)}, "
        f"{r.rate_hz:.4g} Hz measured, reference {r.reference_frame}, axes {r.sensor_axes}"
        for r in recs
    ]
    return _Block(heading, t)


def _inline(value: Any) -> Any:
    """``value`` with its tables written inline (``{ key = value }``)."""
    if not isinstance(value, dict):
        return value
    out = tomlkit.inline_table()
    for k, v in value.items():
        out.append(k, _inline(v))
    return out


def _options(guess: Guess) -> Table:
    """The ``options`` of a guessed layout: each flat option with its reason, the questions as lines
    to uncomment."""
    t = tomlkit.table()
    for key, value in guess.options.items():
        item = tomlkit.item(_inline(value))
        t.add(key, _noted(item, f"{key} = {item.as_string()}", f"CONFIRM: {guess.reasons[key]}"))
    for key, (example, question) in guess.questions.items():
        _remark(
            t,
            f"{key} = {tomlkit.item(example).as_string()}",
            f"FILL IN: {question}; read as UTC until then ({DOCS['layouts']})",
        )
    return t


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


def _entries(recs: Sequence[Recording], sids: Sequence[str], t: Table, key: str = "vehicle_imu") -> None:
    """A role of several sources: ``vehicle_imu = [ {...}, ... ]`` (``key``: the role's dotted key,
    ``head_orientation.driver``) with a comment line per source."""
    arr = tomlkit.array()
    for i, (rec, sid) in enumerate(zip(recs, sids, strict=True)):
        entry = {"sensor": sid, "file": rec.file, **({"stream": rec.stream} if rec.stream else {})}
        arr.append(_inline({**entry, **rec.entry}))
        what = f"source {i + 1}: {rec.file}{' [' + rec.stream + ']' if rec.stream else ''}"
        role = "the timeline" if i == 0 else "CONFIRM"
        _remark(t, f"{what} ({role}{': ' if rec.notes else ''}{'; '.join(rec.notes)})")
    arr.multiline(True)
    _remark(t, f"the sources of one role are merged onto the first ({DOCS['sources']})")
    t.add(tomlkit.key(key.split(".")) if "." in key else key, arr)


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
        if not d.vehicle:
            _remark(tail, f"drive folder {d.id!r}: no vehicle IMU found, left out ({DOCS['layouts']})")
            continue
        vids = [_unique_id(r, owners) for r in d.vehicle]
        for vid in dict.fromkeys(vids):
            mine = [r for r, v in zip(d.vehicle, vids, strict=True) if v == vid]
            sensors.setdefault(vid, _sensor_block(mine, vid, False))
        drives.append(_drive_block(d, vids, sensors, owners, (runs or {}).get(_ident_drive(d.id))))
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
    vids: list[str],
    sensors: dict[str, _Block],
    owners: dict[str, tuple[str, str | None]],
    n_runs: int | None,
) -> _Block:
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
    _roles(t, d)
    for n in d.notes:
        _remark(t, f"note: {n}")
    _blank(t)
    if len(d.vehicle) > 1:
        _entries(d.vehicle, vids, t)
        _blank(t)
    else:
        t.add("vehicle_imu", _entry(d.vehicle[0], vids[0]))
    heads: dict[str, Table] = {}
    for (kind, role), rec in sorted(d.heads.items()):
        files = d.head_sources.get(role, [rec]) if kind == "head_orientation" else [rec]
        sids = [_unique_id(r, owners) for r in files]
        for r, sid in zip(files, sids, strict=True):
            sensors.setdefault(sid, _sensor_block([r], sid, r.file in {v.file for v in d.vehicle}))
        if len(files) > 1:
            _entries(files, sids, t, f"{kind}.{role}")
            continue
        if kind not in heads:
            heads[kind] = tomlkit.table(is_super_table=True)
            t.add(kind, heads[kind])
        heads[kind].add(role, _entry(rec, sids[0]))
    return _Block([], t)


def _roles(t: Table, d: _Drive) -> None:
    """Who drove and rode: placeholders to fill in; without a head sensor one occupant (the driver)
    whose head is taken as rigid with the car."""
    _set(t, "driver", PLACEHOLDER, "FILL IN: the participant who drove")
    if "passenger" in {r for _, r in d.heads}:
        _set(t, "passenger", PLACEHOLDER, "FILL IN: the participant who rode")
    else:
        _remark(t, f'passenger = "{PLACEHOLDER}"', "FILL IN if someone rode (no passenger sensor found)")
    if d.heads:
        return
    rigid = tomlkit.inline_table()
    rigid.append("driver", "vehicle")
    line = f"head_orientation = {rigid.as_string()}"
    why = f"CONFIRM: no head sensor: the head rigid with the car ({DOCS['sources']})"
    t.add("head_orientation", _noted(rigid, line, why))
    _remark(t, "one occupant: keep the role who rode (passenger = ... for an automated car), or both")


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
            f"not used: {' '.join(filter(None, (r.file, r.stream)))} "
            f"({'; '.join(r.notes or r.quantities) or 'no IMU data'})",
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
                "mounting": MOUNTING_ESTIMATE,  # up from the still periods, forward from the accelerations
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
