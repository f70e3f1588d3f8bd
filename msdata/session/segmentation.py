"""A drive's ``segmentation``: how its runs are cut (detected, whole, or windows given in the manifest
or read from an event table), and from which time origin the windows count."""

from __future__ import annotations

import datetime as _dt
import itertools
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

from msdata.session.checker import _Checker
from msdata.session.model import WINDOW_ORIGINS, RunWindowSpec, SegmentationSpec
from msdata.session.paths import _resolve_path
from msdata.session.wording import _show

_SEG_KEYS = [
    "method",
    "windows",
    "events",
    "event_label",
    "origin",
    "threshold_m_s2",
    "window_s",
    "min_duration_s",
    "min_speed_m_s",
]


def _parse_segmentation(ck: _Checker, raw: Any, where: str, runs: tuple[int, ...]) -> SegmentationSpec:
    w = f"{where}, segmentation"
    if raw is None:
        return SegmentationSpec()
    if not isinstance(raw, dict):
        ck.add(w, f"expected a table, found {_show(raw)}")
        return SegmentationSpec()
    ck.keys(raw, w, _SEG_KEYS)
    d = SegmentationSpec()
    given = "windows" in raw or "events" in raw
    method = ck.choice(raw, "method", w, ["auto", "windows", "whole"], "windows" if given else "auto")
    origin = ck.choice(raw, "origin", w, list(WINDOW_ORIGINS), "timeline")
    if "windows" in raw and "events" in raw:
        ck.add(w, "give either 'windows' or 'events' (an event table), not both")
    if method == "windows" and not given:
        ck.add(
            w,
            "method 'windows' needs windows = [{ run = n, start_s = a, end_s = b }, ...] or events = "
            "'events.csv' (start, end, label)",
        )
    if given and method != "windows":
        ck.add(w, f"windows or events given but method is {method!r}: use method = 'windows' or drop them")
    events = None
    before = len(ck.problems)
    if "events" in raw:
        events, table = _event_map(ck, raw, w, origin)
        windows = _read_events(ck, events, raw, w, runs, origin, table) if events is not None else []
    else:
        if "event_label" in raw:
            ck.add(w, "'event_label' selects rows of an event table: give events = 'file.csv'")
        windows = _parse_windows(ck, raw, w, runs, origin)
    if method == "windows" and given and not ("events" in raw and len(ck.problems) > before):
        _check_windows(ck, windows, w, runs)  # an event table's own problems say why runs lack windows
    if method == "whole" and len(runs) != 1:
        ck.add(w, f"method 'whole' makes one run, but the drive lists runs {list(runs)}")
    return SegmentationSpec(
        method=method,
        windows=tuple(windows),
        threshold_m_s2=float(
            ck.number(raw, "threshold_m_s2", w, d.threshold_m_s2, positive=True) or d.threshold_m_s2
        ),
        window_s=float(ck.number(raw, "window_s", w, d.window_s, positive=True) or d.window_s),
        min_duration_s=float(
            ck.number(raw, "min_duration_s", w, d.min_duration_s, positive=True) or d.min_duration_s
        ),
        min_speed_m_s=float(ck.number(raw, "min_speed_m_s", w, d.min_speed_m_s, nonneg=True) or 0.0),
        origin=origin,
        events=events,
    )


def _utc_seconds(val: Any) -> float | None:
    """Seconds since 1970-01-01 UTC of a TOML date-time or an ISO 8601 string (naive = UTC), else None."""
    if isinstance(val, str):
        try:
            val = _dt.datetime.fromisoformat(val.strip().replace("Z", "+00:00"))
        except ValueError:
            return None
    if not isinstance(val, _dt.datetime):
        return None
    if val.tzinfo is None:
        val = val.replace(tzinfo=_dt.UTC)
    return val.timestamp()


def _window_time(ck: _Checker, item: Mapping[str, Any], key: str, where: str, origin: str) -> float | None:
    """A window edge: ``start_s``/``end_s`` seconds from the origin, or (``origin = "utc"``) ``start``/``end``
    as TOML date-times or ISO strings."""
    if origin == "utc":
        if f"{key}_s" in item:
            ck.add(where, f"origin 'utc' takes {key} = <date-time> (e.g. 2024-05-03T10:15:00Z), not {key}_s")
            return None
        if key not in item:
            ck.add(where, f"missing required key {key!r} (a UTC date-time such as 2024-05-03T10:15:00Z)")
            return None
        sec = _utc_seconds(item[key])
        if sec is None:
            ck.add(where, f"key {key!r}: expected a UTC date-time, found {_show(item[key])}")
        return sec
    if key in item:
        ck.add(where, f"key {key!r} is a date-time edge for origin = 'utc'; give {key}_s (seconds) here")
        return None
    return ck.number(item, f"{key}_s", where, None, required=True)


def _parse_windows(
    ck: _Checker, raw: Mapping[str, Any], w: str, runs: tuple[int, ...], origin: str
) -> list[RunWindowSpec]:
    windows: list[RunWindowSpec] = []
    raw_w = ck.get(raw, "windows", w, list, default=None, what="a list of {run, start_s, end_s} tables")
    for j, item in enumerate(raw_w or []):
        ww = f"{w}, windows[{j}]"
        if not isinstance(item, dict):
            ck.add(ww, f"expected a table {{ run, start_s, end_s }}, found {_show(item)}")
            continue
        ck.keys(item, ww, ["run", "start_s", "end_s"] if origin != "utc" else ["run", "start", "end"])
        run = ck.get(item, "run", ww, int, required=True)
        a = _window_time(ck, item, "start", ww, origin)
        b = _window_time(ck, item, "end", ww, origin)
        if run is None or a is None or b is None:
            continue
        if b <= a:
            ck.add(ww, f"expected start < end, found {a!r}, {b!r}")
            continue
        if run not in runs:
            ck.add(ww, f"run {run} is not among this drive's runs {list(runs)}")
        windows.append(RunWindowSpec(int(run), float(a), float(b)))
    return windows


def _check_windows(ck: _Checker, windows: list[RunWindowSpec], w: str, runs: tuple[int, ...]) -> None:
    got = [x.run for x in windows]
    for r in runs:
        if got.count(r) == 0:
            ck.add(w, f"run {r} has no window")
        elif got.count(r) > 1:
            ck.add(w, f"run {r} has {got.count(r)} windows, expected one")
    ordered = sorted(windows, key=lambda x: x.start_s)
    for x, y in itertools.pairwise(ordered):
        if y.start_s < x.end_s:
            ck.add(w, f"windows of runs {x.run} and {y.run} overlap")


_EVENT_COLUMNS = {"start": ("start", "start_s"), "end": ("end", "end_s"), "label": ("label",)}

EVENT_UNITS: Mapping[str, float] = MappingProxyType({"s": 1.0, "ms": 1e-3, "min": 60.0})
"""Units of an event table's times (``events = { ..., unit = "ms" }``) → seconds."""

_EVENT_KEYS = ("file", "start", "end", "label", "unit", "offset_s")


@dataclass(frozen=True)
class _EventTable:
    """How to read an event table: its start / end / label column names (``None``: the default names of
    :data:`_EVENT_COLUMNS`), the unit of its times and the seconds added to each after the unit."""

    columns: Mapping[str, str | None]
    scale: float = 1.0
    offset_s: float = 0.0


def _event_map(ck: _Checker, raw: Mapping[str, Any], w: str, origin: str) -> tuple[Path | None, _EventTable]:
    """``events = "file.csv"`` or ``events = { file = ..., start = ..., end = ..., label = ..., unit = "s",
    offset_s = 0.0 }``: the table's path and how to read it."""
    spec = raw["events"]
    if not isinstance(spec, dict):
        return _resolve_path(ck, raw, "events", w), _EventTable(dict.fromkeys(_EVENT_COLUMNS))
    where = f"{w}, events"
    ck.keys(spec, where, _EVENT_KEYS)
    names = {k: ck.get(spec, k, where, str, what="a column name") for k in _EVENT_COLUMNS}
    unit = ck.choice(spec, "unit", where, list(EVENT_UNITS), "s")
    offset = ck.number(spec, "offset_s", where, 0.0) or 0.0
    if origin == "utc" and ("unit" in spec or "offset_s" in spec):
        ck.add(
            where, "unit and offset_s apply to times in seconds; with origin = 'utc' the times are date-times"
        )
    return _resolve_path(ck, spec, "file", where), _EventTable(names, EVENT_UNITS[unit], float(offset))


def _event_rows(
    ck: _Checker, path: Path, where: str, table: _EventTable
) -> tuple[list[dict[str, str]], dict[str, str]]:
    """The rows of an event table and its ``start`` / ``end`` / ``label`` column names (those ``table``
    names, else the defaults; ``[]`` and one problem per missing column when it cannot be read or lacks
    one)."""
    import csv

    try:
        with path.open(newline="", encoding="utf-8-sig") as fh:
            sample = fh.read(4096)
            fh.seek(0)
            dialect = csv.Sniffer().sniff(sample, delimiters=",;\t") if sample.strip() else csv.excel
            rows = list(csv.DictReader(fh, dialect=dialect))
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        ck.add(where, f"cannot read the event table: {err}")
        return [], {}
    header = {(k or "").strip().lower(): k for k in (rows[0].keys() if rows else [])}
    cols = {}
    for key, names in _EVENT_COLUMNS.items():
        given = table.columns.get(key)
        wanted = (given.strip().lower(),) if given else names
        found = next((header[n] for n in wanted if n in header), None)
        if found is None:
            expected = f"the column {given!r} (events.{key})" if given else f"a column {' or '.join(names)}"
            fix = "" if given else f"; name yours with events = {{ file = ..., {key} = '<column>' }}"
            ck.add(where, f"missing column {key!r}: expected {expected}; found {sorted(header)}{fix}")
        else:
            cols[key] = found
    return (rows, cols) if len(cols) == len(_EVENT_COLUMNS) else ([], {})


def _pick_events(
    ck: _Checker,
    rows: list[dict[str, str]],
    cols: dict[str, str],
    rx: re.Pattern[str] | None,
    origin: str,
    where: str,
    table: _EventTable,
) -> list[tuple[float, float, str, int]]:
    """(start, end, label, line) of the rows whose label matches ``rx``, in time order; times in
    seconds (``table``'s unit, plus its offset)."""
    picked: list[tuple[float, float, str, int]] = []
    for i, row in enumerate(rows, start=2):
        label = (row[cols["label"]] or "").strip()
        if rx is not None and not rx.search(label):
            continue
        edges = []
        for key in ("start", "end"):
            cell = (row[cols[key]] or "").strip()
            val = _utc_seconds(cell) if origin == "utc" else _float_or_none(cell)
            if val is not None and origin != "utc":
                val = val * table.scale + table.offset_s
            if val is None:
                what = "a UTC date-time" if origin == "utc" else f"seconds from the origin {origin!r}"
                ck.add(where, f"line {i}, column {cols[key]!r}: expected {what}, found {cell!r}")
            edges.append(val)
        if edges[0] is not None and edges[1] is not None:
            picked.append((edges[0], edges[1], label, i))
    return sorted(picked)


def _read_events(
    ck: _Checker,
    path: Path,
    raw: Mapping[str, Any],
    w: str,
    runs: tuple[int, ...],
    origin: str,
    table: _EventTable,
) -> list[RunWindowSpec]:
    """The run windows of an event table: a CSV with the columns ``start``, ``end`` (seconds from the
    origin, or date-times for ``origin = "utc"``) and ``label``. The rows whose label matches
    ``event_label`` (a regular expression, searched; default every row) are the runs; a row's run is the
    first integer in its label when every selected label has one, else the selected rows in time order
    are the drive's runs in order."""
    where = f"{w}, events {str(path)!r}"
    if not path.is_file():
        return []
    pattern = ck.get(raw, "event_label", w, str, default=None, what="a regular expression")
    try:
        rx = re.compile(pattern) if pattern else None
    except re.error as err:
        ck.add(w, f"key 'event_label': invalid regular expression {pattern!r} ({err})")
        return []
    rows, cols = _event_rows(ck, path, where, table)
    picked = _pick_events(ck, rows, cols, rx, origin, where, table) if cols else []
    if cols and not picked:
        ck.add(where, "no event row selected" + (f" by event_label {pattern!r}" if pattern else ""))
    if not picked:
        return []
    numbers = [re.search(r"\d+", p[2]) for p in picked]
    if all(numbers):
        nums = [int(m.group()) for m in numbers if m is not None]
    elif len(picked) == len(runs):
        nums = list(runs)
    else:
        ck.add(
            where,
            f"{len(picked)} event rows selected for the runs {list(runs)}: label them with their run number "
            "(e.g. 'run 2') or select exactly one row per run with event_label",
        )
        return []
    out = []
    for (a, b, label, line), run in zip(picked, nums, strict=True):
        if b <= a:
            ck.add(where, f"line {line}: expected start < end, found {a!r}, {b!r}")
        elif run not in runs:
            msg = f"line {line}: run {run} (label {label!r}) is not among this drive's runs {list(runs)}"
            ck.add(where, msg)
        else:
            out.append(RunWindowSpec(run, float(a), float(b), label))
    return out


def _float_or_none(text: str) -> float | None:
    try:
        v = float(text)
    except ValueError:
        return None
    return v if math.isfinite(v) else None
