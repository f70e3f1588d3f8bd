"""The ``[[drives]]`` entries: a drive's condition, runs and occupants, its streams (each a sensor and a
file, or several sources merged), segmentation, still periods, ratings and ``after`` chain; the checks
across drives (duplicate runs, ``after`` chains, one recording per occupant)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from msdata.ratings import RatingsSpec, read_ratings
from msdata.session.checker import _Checker, _Known
from msdata.session.model import (
    ROLES,
    ClockSpec,
    DriveSpec,
    Participant,
    SensorKind,
    SensorSpec,
    SourceSpec,
    StreamSpec,
)
from msdata.session.paths import _check_format, _check_input, _check_options, _entry_options, _resolve_path
from msdata.session.segmentation import _parse_segmentation
from msdata.session.sensors import _parse_clock, _parse_mounting, _parse_span
from msdata.session.wording import _hint, _show

_ENTRY_KEYS = ["sensor", "file", "stream", "format", "options", "mounting", "clock", "quantities"]

_DRIVE_KEYS = [
    "id",
    "condition",
    "runs",
    "run",
    "driver",
    "passenger",
    "notes",
    "vehicle_imu",
    "head_orientation",
    "head_acc",
    "segmentation",
    "still",
    "ratings",
    "after",
    "gap_before_s",
]

_Identity = tuple[str, str, tuple[int, ...], dict[str, str | None]]
"""A drive's (id, condition, runs, role → participant), for the cross-drive checks."""


def _parse_drives(
    ck: _Checker, entries: list[Any], known: _Known
) -> tuple[dict[str, DriveSpec], list[_Identity]]:
    """The ``[[drives]]`` by id, and the identity of every drive that has one (for the cross-drive
    checks)."""
    drives: dict[str, DriveSpec] = {}
    identities: list[_Identity] = []
    for i, raw in enumerate(entries):
        dspec = _parse_drive(ck, raw, i, known, identities)
        if dspec is None:
            continue
        if dspec.id in drives:
            ck.add(f"drives[{i}]", f"duplicate drive id {dspec.id!r}")
            continue
        drives[dspec.id] = dspec
    return drives, identities


def _parse_drive(
    ck: _Checker, raw: Any, i: int, known: _Known, identities: list[_Identity]
) -> DriveSpec | None:
    """One ``[[drives]]`` entry; its identity (id, condition, runs, people) goes to ``identities`` for the
    cross-drive checks even when a stream of it is invalid."""
    w = f"drives[{i}]"
    if not isinstance(raw, dict):
        ck.add(w, f"expected a table, found {_show(raw)}")
        return None
    did = ck.name(raw, "id", w)
    if did:
        w = f"drive {did!r}"
    ck.keys(raw, w, _DRIVE_KEYS)
    condition = _drive_condition(ck, raw, w)
    runs = _drive_runs(ck, raw, w)
    people = _drive_people(ck, raw, w, known.participants)
    notes = ck.get(raw, "notes", w, str, default="")
    vehicle = _drive_vehicle(ck, raw, w, known)
    heads, rigid = _drive_heads(ck, raw, w, known)
    seg = _parse_segmentation(ck, raw.get("segmentation"), w, runs or ())
    stills = _parse_stills(ck, raw.get("still"), f"{w}, still")
    ratings = _parse_ratings(ck, raw.get("ratings"), f"{w}, ratings", known.participants, people)
    after, gap = _drive_after(ck, raw, w)
    if did is not None and condition is not None and runs is not None:
        identities.append((did, condition, runs, people))
    if did is None or condition is None or runs is None or vehicle is None:
        return None
    if people["driver"] is None and people["passenger"] is None:
        return None
    return DriveSpec(
        id=did,
        condition=condition,
        runs=runs,
        driver=people["driver"],
        passenger=people["passenger"],
        vehicle_imu=vehicle,
        head_orientation=heads["head_orientation"],
        head_acc=heads["head_acc"],
        vehicle_heads=tuple(r for r in ROLES if r in rigid),
        segmentation=seg,
        stills=stills,
        notes=str(notes),
        ratings=ratings,
        after=after,
        gap_before_s=gap,
    )


def _drive_after(ck: _Checker, raw: Mapping[str, Any], w: str) -> tuple[str | None, float | None]:
    """``after`` (a drive id) and ``gap_before_s`` (≥ 0 s): given together or not at all."""
    after = ck.get(raw, "after", w, str, default=None, what="the id of the drive recorded just before")
    gap = ck.number(raw, "gap_before_s", w, None, nonneg=True)
    if (after is None) != (gap is None):
        ck.add(
            w, "keys 'after' and 'gap_before_s' go together: the drive before this one and the time between"
        )
        return None, None
    return after, None if gap is None else float(gap)


def _drive_condition(ck: _Checker, raw: Mapping[str, Any], w: str) -> str | None:
    """The drive's ``condition`` (a non-empty string)."""
    condition = ck.get(raw, "condition", w, str, required=True, what="a condition name such as 'mild'")
    if isinstance(condition, str) and not condition.strip():
        ck.add(w, "key 'condition': empty string")
        return None
    return condition


def _drive_runs(ck: _Checker, raw: Mapping[str, Any], w: str) -> tuple[int, ...] | None:
    """The run numbers: ``runs = [1, 2, 3]`` (checked: distinct, ≥ 0) or ``run = n``."""
    if "runs" in raw and "run" in raw:
        ck.add(w, "give either 'runs' (a list) or 'run' (one number), not both")
        return None
    if "run" in raw:
        val = ck.get(raw, "run", w, int)
        return None if val is None else (int(val),)
    if "runs" not in raw:
        ck.add(w, "missing required key 'runs' (the run numbers recorded in this drive, e.g. [1, 2, 3])")
        return None
    val = raw["runs"]
    if not (
        isinstance(val, list) and val and all(isinstance(v, int) and not isinstance(v, bool) for v in val)
    ):
        ck.add(w, f"key 'runs': expected a non-empty list of integers, found {_show(val)}")
        return None
    runs = tuple(int(v) for v in val)
    dups = sorted({v for v in runs if runs.count(v) > 1})
    if dups:
        ck.add(w, f"duplicate run number(s) {dups} in 'runs'")
    if any(v < 0 for v in runs):
        ck.add(w, f"run numbers must be ≥ 0, found {list(runs)}")
    return runs


def _drive_people(
    ck: _Checker, raw: Mapping[str, Any], w: str, participants: Mapping[str, Participant]
) -> dict[str, str | None]:
    """Role → participant id (``None`` for a role the drive has not); at least one, two different."""
    people: dict[str, str | None] = {}
    for role in ROLES:
        pid = ck.get(raw, role, w, str, what="a participant id")
        if pid is not None and pid not in participants:
            ck.add(w, f"{role}: unknown participant {pid!r}{_hint(pid, participants)}")
        people[role] = pid
    if not any(r in raw for r in ROLES):
        ck.add(w, "missing key 'driver' or 'passenger' (a drive needs at least one participant)")
    if people["driver"] is not None and people["driver"] == people["passenger"]:
        ck.add(w, f"driver and passenger are the same participant {people['driver']!r}")
    return people


def _drive_vehicle(ck: _Checker, raw: Mapping[str, Any], w: str, known: _Known) -> StreamSpec | None:
    """The required vehicle IMU stream."""
    if "vehicle_imu" not in raw:
        ck.add(w, "missing required table [drives.vehicle_imu] (sensor = ..., file = ...)")
        return None
    return _parse_role(
        ck, raw["vehicle_imu"], f"{w}, vehicle_imu", kind="vehicle_imu", role=None, known=known
    )


def _drive_heads(
    ck: _Checker, raw: Mapping[str, Any], w: str, known: _Known
) -> tuple[dict[str, dict[str, StreamSpec]], list[str]]:
    """The head streams (kind → role → stream) and the roles whose head is rigid with the car
    (``head_orientation.<role> = "vehicle"``), which take no head accelerometer."""
    heads: dict[str, dict[str, StreamSpec]] = {"head_orientation": {}, "head_acc": {}}
    rigid: list[str] = []
    kind: SensorKind
    for kind in ("head_orientation", "head_acc"):
        if kind in raw:
            _drive_head_table(ck, raw, w, kind, known, heads[kind], rigid)
    for role in rigid:
        if role in heads["head_acc"]:
            ck.add(
                f"{w}, head_acc.{role}",
                f"the {role}'s head is declared rigid with the vehicle (head_orientation.{role} = "
                "'vehicle'): its specific force is the vehicle's; drop the head accelerometer",
            )
    return heads, rigid


def _drive_head_table(
    ck: _Checker,
    raw: Mapping[str, Any],
    w: str,
    kind: SensorKind,
    known: _Known,
    out: dict[str, StreamSpec],
    rigid: list[str],
) -> None:
    """The ``head_orientation`` or ``head_acc`` table: a stream per role into ``out``; a
    ``head_orientation`` role given as ``"vehicle"`` into ``rigid``."""
    tab = raw[kind]
    if not isinstance(tab, dict):
        ck.add(f"{w}, {kind}", f"expected a table with 'driver' and/or 'passenger', found {_show(tab)}")
        return
    ck.keys(tab, f"{w}, {kind}", ROLES)
    for role in ROLES:
        if role not in tab:
            continue
        where = f"{w}, {kind}.{role}"
        if role not in raw:
            ck.add(where, f"a {role} stream is given but the drive has no {role!r}")
        if tab[role] == "vehicle" and kind == "head_orientation":
            rigid.append(role)
            continue
        if isinstance(tab[role], str):
            ck.add(
                where,
                "expected a stream entry { sensor = ..., file = ... }"
                + (" or 'vehicle' (a head rigid with the car)" if kind == "head_orientation" else "")
                + f", found {tab[role]!r}",
            )
            continue
        spec = _parse_role(ck, tab[role], where, kind=kind, role=role, known=known)
        if spec is not None:
            out[role] = spec


def _parse_role(
    ck: _Checker, raw: Any, where: str, *, kind: SensorKind, role: str | None, known: _Known
) -> StreamSpec | None:
    """A role's stream entry: one table, or a list of tables (several sources merged onto the first)."""
    if not isinstance(raw, list):
        return _parse_entry(ck, raw, where, kind=kind, role=role, known=known)
    if not raw:
        ck.add(where, "expected at least one source { sensor = ..., file = ... }, found an empty list")
        return None
    first = _parse_entry(ck, raw[0], f"{where}[0]", kind=kind, role=role, known=known, multi=True)
    sources = []
    for i, item in enumerate(raw[1:], start=1):
        w = f"{where}[{i}]"
        spec = _parse_entry(ck, item, w, kind=kind, role=role, known=known, source=i, multi=True)
        if spec is None:
            continue
        if isinstance(item, dict) and "mounting" in item:
            ck.add(
                w,
                "a further source takes the mounting of the first source (all sources of a role share its "
                "axes): give 'mounting' in the first entry",
            )
        has_clock = isinstance(item, dict) and "clock" in item
        sources.append(
            SourceSpec(
                sensor=spec.sensor,
                path=spec.path,
                format=spec.format,
                stream=spec.stream,
                options=spec.options,
                rate_hz=spec.rate_hz,
                reference_frame=spec.reference_frame,
                sensor_axes=spec.sensor_axes,
                vector_frame=spec.vector_frame,
                clock=spec.clock if has_clock else ClockSpec(),
                quantities=spec.quantities,
            )
        )
    if first is None or len(sources) != len(raw) - 1:
        return None
    return dataclasses.replace(first, sources=tuple(sources))


def _parse_entry(
    ck: _Checker,
    raw: Any,
    where: str,
    *,
    kind: SensorKind,
    role: str | None,
    known: _Known,
    source: int = 0,
    multi: bool = False,
) -> StreamSpec | None:
    """One stream entry ``{ sensor = ..., file = ..., ... }``: the sensor's settings with the entry's
    overrides; ``None`` (and the problems) when invalid."""
    if not isinstance(raw, dict):
        ck.add(where, f"expected a table with 'sensor' and 'file', found {_show(raw)}")
        return None
    ck.keys(raw, where, _ENTRY_KEYS)
    sid = ck.get(raw, "sensor", where, str, required=True, what="a sensor id")
    path = _resolve_path(ck, raw, "file", where)
    sensor = _entry_sensor(ck, sid, where, kind, known)
    options = ck.get(raw, "options", where, dict, default={}, what="a table of reader options")
    mounting = _parse_mounting(ck, raw["mounting"], where) if "mounting" in raw else None
    clock = _entry_clock(ck, raw, where, kind=kind, source=source, multi=multi)
    quantities = _parse_quantities(ck, raw, where)
    fmt = _check_format(ck, raw, where)
    if fmt:
        _check_options(ck, options, fmt, where)
    stream = ck.get(raw, "stream", where, str)
    merged = _entry_options(ck, sensor, options, where)
    if (
        sensor is None
        or path is None
        or fmt is False
        or ("mounting" in raw and mounting is None)
        or ("clock" in raw and clock is None)
    ):
        return None
    fmt = fmt if fmt is not None else sensor.format
    if ck.check_files:
        _check_input(ck, where, path, fmt, merged, sensor_options=set(sensor.options))
    return StreamSpec(
        kind=kind,
        role=role,
        sensor=sensor.id,
        path=path,
        format=fmt,
        stream=stream if stream is not None else sensor.stream,
        options=merged,
        rate_hz=sensor.rate_hz,
        reference_frame=sensor.reference_frame,
        sensor_axes=sensor.sensor_axes,
        vector_frame=sensor.vector_frame,
        mounting=mounting if mounting is not None else sensor.mounting,
        clock=clock if clock is not None else sensor.clock,
        quantities=quantities,
    )


def _entry_sensor(
    ck: _Checker, sid: str | None, where: str, kind: SensorKind, known: _Known
) -> SensorSpec | None:
    """The sensor an entry names, when it is known and of the entry's kind (an invalid sensor was
    reported already: no "unknown sensor" for it)."""
    if sid is None:
        return None
    if sid not in known.sensors:
        if sid not in known.bad_sensors:
            ck.add(
                where,
                f"unknown sensor {sid!r}{_hint(sid, known.sensors)}; known sensors: "
                f"{', '.join(known.sensors) or 'none'}",
            )
        return None
    sensor = known.sensors[sid]
    if sensor.kind != kind:
        ck.add(where, f"sensor {sid!r} is a {sensor.kind!r}, expected a {kind!r} sensor here")
        return None
    return sensor


def _entry_clock(
    ck: _Checker, raw: Mapping[str, Any], where: str, *, kind: SensorKind, source: int, multi: bool
) -> ClockSpec | None:
    """An entry's ``clock`` override (``None`` when absent or invalid); the vehicle IMU's first source
    is the reference timeline, its clock only ``"shared"``."""
    clock = _parse_clock(ck, raw["clock"], where) if "clock" in raw else None
    if kind == "vehicle_imu" and clock is not None and clock.method != "shared" and source == 0:
        ck.add(
            f"{where}, clock",
            f"the vehicle IMU's clock is the reference timeline: expected 'shared', found {clock.method!r}"
            + (" (a further source's clock maps it onto the first source)" if multi else ""),
        )
    return clock


def _parse_quantities(ck: _Checker, raw: Mapping[str, Any], where: str) -> tuple[str, ...]:
    """``quantities = ["acc", "gyr", "orientation", "speed", ...]``: what a source provides."""
    val = ck.get(raw, "quantities", where, list, default=[], what="a list of quantity names")
    if not all(isinstance(v, str) and v for v in val):
        ck.add(
            where, f"key 'quantities': expected names such as 'acc', 'gyr', 'orientation', found {_show(val)}"
        )
        return ()
    if "quantities" in raw and not val:
        ck.add(where, "key 'quantities': an empty list takes nothing from this source")
    return tuple(val)


def _parse_ratings(
    ck: _Checker,
    raw: Any,
    where: str,
    participants: Mapping[str, Participant],
    people: Mapping[str, str | None],
) -> RatingsSpec | None:
    """``ratings = "file.csv"`` or ``ratings = { file = "file.csv" }``: the drive's MISC ratings, read and
    validated now (msdata.ratings), every problem naming the file and line."""
    if raw is None:
        return None
    if isinstance(raw, str):
        path = _resolve_path(ck, {"ratings": raw}, "ratings", where)
    elif isinstance(raw, dict):
        ck.keys(raw, where, ["file"])
        path = _resolve_path(ck, raw, "file", where)
    else:
        ck.add(where, f"expected a file path or a table {{ file = '...' }}, found {_show(raw)}")
        return None
    if path is None or not ck.check_files or not path.is_file():
        return None
    shown = path.relative_to(ck.root) if path.is_relative_to(ck.root) else path
    spec, problems = read_ratings(
        path, known=participants, people=[p for p in people.values() if p], name=str(shown)
    )
    for msg in problems:
        ck.add(where, msg)
    return spec


def _parse_stills(ck: _Checker, raw: Any, where: str) -> tuple[tuple[float, float], ...]:
    """``still = { start_s, end_s }`` or a list of them (or of ``[start_s, end_s]`` pairs)."""
    if raw is None:
        return ()
    items = raw if isinstance(raw, list) and raw and not isinstance(raw[0], int | float) else [raw]
    out = [
        _parse_span(ck, item, f"{where}[{i}]" if len(items) > 1 else where) for i, item in enumerate(items)
    ]
    return tuple(sorted(x for x in out if x is not None))


def _check_duplicate_runs(ck: _Checker, identities: list[_Identity]) -> None:
    """A participant in the same role, condition and run in two drives."""
    slots: dict[tuple[str, str, int, str], str] = {}
    for did, cond, runs, people in identities:
        for role in ROLES:
            pid = people.get(role)
            if pid is None:
                continue
            for run in sorted(set(runs)):
                key = (pid, cond, run, role)
                if key in slots:
                    ck.add(
                        f"drive {did!r}",
                        f"duplicate run: participant {pid!r} is {role} in condition {cond!r} "
                        f"run {run} in drives {slots[key]!r} and {did!r}",
                    )
                else:
                    slots[key] = did


def _check_after(ck: _Checker, drives: Mapping[str, DriveSpec]) -> None:
    """Every ``after`` names another drive of the same condition and occupants, without a loop."""
    for did, d in drives.items():
        if d.after is None:
            continue
        prev = drives.get(d.after)
        w = f"drive {did!r}"
        if prev is None or prev.id == did:
            ck.add(
                w,
                f"key 'after': {d.after!r} is not another drive of the session"
                + _hint(d.after, list(drives)),
            )
        elif (prev.condition, prev.driver, prev.passenger) != (d.condition, d.driver, d.passenger):
            ck.add(
                w,
                f"key 'after': drive {d.after!r} has condition {prev.condition!r}, driver {prev.driver!r}, "
                f"passenger {prev.passenger!r}; this one {d.condition!r}, {d.driver!r}, {d.passenger!r} "
                "(an exposure chains the recordings of the same people in the same condition)",
            )
    for did in drives:
        seen, cur = {did}, drives[did].after
        while cur is not None and cur in drives:
            if cur in seen:
                ck.add(f"drive {did!r}", "key 'after': the drives' 'after' keys form a loop")
                break
            seen.add(cur)
            cur = drives[cur].after


def _check_one_recording_per_role(ck: _Checker, drives: Mapping[str, DriveSpec]) -> None:
    """The driver's and the passenger's head sensors of a drive are different recordings: the same file
    and stream for both roles is a copy-paste error that would give two people identical head data."""
    for did, d in drives.items():
        for kind, table in (("head_orientation", d.head_orientation), ("head_acc", d.head_acc)):
            a, b = table.get("driver"), table.get("passenger")
            if a is None or b is None:
                continue
            if (a.path.resolve(), a.stream) == (b.path.resolve(), b.stream):
                where = f" (stream {a.stream!r})" if a.stream else ""
                ck.add(
                    f"drive {did!r}",
                    f"{kind}.driver and {kind}.passenger are the same recording ({a.path.name}{where}): "
                    "each occupant needs their own sensor's file or stream",
                )
