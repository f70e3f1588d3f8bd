"""Participants' MISC ratings of a drive: read and validate a ratings table (CSV).

A drive may carry a ratings table (``ratings = "file.csv"`` in its ``[[drives]]`` entry): one row per
rating, the participant who gave it, when, and the MISC value (the 0–10 misery scale of car and bus
studies). :func:`read_ratings` checks every row before anything is analysed and returns every problem,
each naming the file, the line, the field, what was expected and what was found. The times are
placed on the vehicle timeline by the drive pipeline (``msdata.pipeline.ratings``), which needs the
recording for that.

Columns (header row required, any order, names case-sensitive):

==============  ========  =====================================================================
column          required  meaning
==============  ========  =====================================================================
``participant``  yes      participant id: the drive's driver or passenger
``time_s``       one of   time of the rating on the drive's vehicle timeline, s (the timeline of
                 these    every time in msdata: seconds since the vehicle IMU's epoch)
``clock_time``   two      wall-clock time, ISO 8601 with a UTC offset (``2018-06-12T07:03:00Z``,
                          ``2018-06-12T09:03:00+02:00``); needs a vehicle IMU with an absolute clock
``misc``         yes      the rating, a number in [0, 10] (MISC: 0 no problems … 10 vomiting)
``note``         no       free text
==============  ========  =====================================================================

>>> import tempfile, pathlib
>>> p = pathlib.Path(tempfile.mkdtemp()) / "ratings.csv"
>>> _ = p.write_text("participant,time_s,misc,note\\nP01,60,1,\\nP02,60,12,\\n")
>>> spec, problems = read_ratings(p, known={"P01", "P02"}, people={"P01", "P02"})
>>> print(problems[0])
ratings.csv line 3, field 'misc': expected a MISC rating, a number in [0, 10], found '12'
"""

from __future__ import annotations

import csv
import datetime as _dt
import difflib
import math
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

__all__ = ["MISC_RANGE", "RATING_TIME_COLUMNS", "Rating", "RatingsSpec", "parse_clock_time", "read_ratings"]

MISC_RANGE = (0.0, 10.0)
"""The MISC scale: 0 (no problems) to 10 (vomiting)."""

RATING_TIME_COLUMNS = ("time_s", "clock_time")
"""The two ways a ratings table gives times (exactly one per file)."""

_COLUMNS = ("participant", *RATING_TIME_COLUMNS, "misc", "note")


@dataclass(frozen=True)
class Rating:
    """One rating, as the file gives it.

    Attributes
    ----------
    line
        Line number in the file (the header is line 1).
    participant
        Participant id.
    time_s
        Vehicle-timeline time, s (``None`` when the file gives clock times).
    clock_ns
        Wall-clock time as integer nanoseconds since 1970-01-01 UTC (``None`` with ``time_s``).
    clock_time
        The clock time as written (``""`` with ``time_s``).
    misc
        The rating, 0–10.
    note
        Free text.
    """

    line: int
    participant: str
    time_s: float | None
    clock_ns: int | None
    clock_time: str
    misc: float
    note: str = ""


@dataclass(frozen=True)
class RatingsSpec:
    """A drive's ratings table, validated (:func:`read_ratings`).

    Attributes
    ----------
    path
        The file (absolute).
    time: ``"time_s"`` or ``"clock_time"``
        Which time column the file has.
    rows
        The ratings in file order.
    """

    path: Path
    time: Literal["time_s", "clock_time"]
    rows: tuple[Rating, ...]


def parse_clock_time(text: str) -> int:
    """An ISO 8601 date-time with a UTC offset → integer ns since 1970-01-01 UTC.

    >>> parse_clock_time("1970-01-01T00:00:01.5Z"), parse_clock_time("1970-01-01T02:00:00+02:00")
    (1500000000, 0)

    Raises
    ------
    ValueError
        Not ISO 8601, or no UTC offset (a time without an offset is ambiguous).
    """
    t = _dt.datetime.fromisoformat(text.strip())
    if t.tzinfo is None or t.utcoffset() is None:
        raise ValueError("no UTC offset")
    delta = t - _dt.datetime(1970, 1, 1, tzinfo=_dt.UTC)
    return (delta.days * 86_400 + delta.seconds) * 1_000_000_000 + delta.microseconds * 1000


def _hint(word: str, choices: Iterable[str]) -> str:
    close = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _header_problems(header: list[str], name: str) -> tuple[list[str], str | None]:
    problems = []
    for col in header:
        if col not in _COLUMNS:
            problems.append(
                f"{name} line 1: unknown column {col!r}{_hint(col, _COLUMNS)}; expected the columns "
                "participant, time_s or clock_time, misc, and optionally note"
            )
    for col in ("participant", "misc"):
        if col not in header:
            problems.append(f"{name} line 1: missing column {col!r}")
    times = [c for c in RATING_TIME_COLUMNS if c in header]
    if len(times) != 1:
        problems.append(
            f"{name} line 1: expected exactly one time column, time_s (vehicle timeline, s) or clock_time "
            f"(ISO 8601 with a UTC offset), found {times or 'none'}"
        )
    if len(set(header)) != len(header):
        problems.append(f"{name} line 1: duplicate column names in {header}")
    return problems, times[0] if len(times) == 1 else None


def _row(
    values: dict[str, str], line: int, name: str, time_col: str, known: set[str], people: set[str]
) -> tuple[Rating | None, list[str]]:
    where = f"{name} line {line}"
    problems = []
    pid = values.get("participant", "").strip()
    if pid not in known:
        problems.append(
            f"{where}, field 'participant': expected a participant of the session, found {pid!r}"
            + _hint(pid, known)
        )
    elif pid not in people:
        problems.append(
            f"{where}, field 'participant': expected the drive's driver or passenger "
            f"({', '.join(sorted(people))}), found {pid!r}"
        )
    raw = values.get(time_col, "").strip()
    time_s: float | None = None
    clock_ns: int | None = None
    if time_col == "time_s":
        try:
            time_s = float(raw)
        except ValueError:
            time_s = math.nan
        if not math.isfinite(time_s):
            problems.append(f"{where}, field 'time_s': expected a time in seconds, found {raw!r}")
    else:
        try:
            clock_ns = parse_clock_time(raw)
        except ValueError:
            problems.append(
                f"{where}, field 'clock_time': expected an ISO 8601 date-time with a UTC offset "
                f"(e.g. 2018-06-12T07:03:00Z), found {raw!r}"
            )
    text = values.get("misc", "").strip()
    try:
        misc = float(text)
    except ValueError:
        misc = math.nan
    lo, hi = MISC_RANGE
    if not (math.isfinite(misc) and lo <= misc <= hi):
        problems.append(f"{where}, field 'misc': expected a MISC rating, a number in [0, 10], found {text!r}")
    if problems:
        return None, problems
    rating = Rating(
        line, pid, time_s, clock_ns, raw if clock_ns is not None else "", misc, values.get("note", "")
    )
    return rating, []


def read_ratings(
    path: str | Path, *, known: Iterable[str], people: Iterable[str], name: str | None = None
) -> tuple[RatingsSpec | None, list[str]]:
    """Read and validate a ratings table.

    Parameters
    ----------
    path
        The CSV file (UTF-8, a byte-order mark is allowed).
    known
        The session's participant ids.
    people
        The drive's participants (driver and passenger): only they may have ratings in it.
    name
        How the file is named in the problems (default: its file name).

    Returns
    -------
    (RatingsSpec or None, list of str)
        The table (``None`` when any problem was found) and every problem, each naming the file, the
        line and the field, what was expected and what was found. Duplicate ratings (the same
        participant and time twice) are problems too.
    """
    p = Path(path)
    label = name or p.name
    try:
        text = p.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as err:
        return None, [f"{label}: cannot read the ratings table: {err}"]
    reader = csv.reader(text.splitlines())
    rows = list(reader)
    if not rows or not any(c.strip() for c in rows[0]):
        return None, [f"{label}: empty ratings table: expected a header row and one row per rating"]
    header = [c.strip() for c in rows[0]]
    problems, time_col = _header_problems(header, label)
    if problems or time_col is None:
        return None, problems
    out, problems = _rating_rows(rows[1:], header, label, time_col, set(known), set(people))
    if not out and not problems:
        problems.append(f"{label}: no ratings: expected one row per rating after the header")
    if problems:
        return None, problems
    return RatingsSpec(path=p.resolve(), time=time_col, rows=tuple(out)), []  # type: ignore[arg-type]


def _rating_rows(
    rows: list[list[str]], header: list[str], label: str, time_col: str, known: set[str], people: set[str]
) -> tuple[list[Rating], list[str]]:
    """The ratings of the table's rows after the header (line 2 on; blank rows skipped) and the
    problems found in them, duplicate ratings (same participant and time) included."""
    problems: list[str] = []
    out: list[Rating] = []
    seen: dict[tuple[str, str], int] = {}
    for i, cells in enumerate(rows, start=2):
        if not any(c.strip() for c in cells):
            continue
        if len(cells) > len(header):
            problems.append(f"{label} line {i}: expected {len(header)} fields, found {len(cells)}")
            continue
        values = dict(zip(header, cells, strict=False))
        rating, bad = _row(values, i, label, time_col, known, people)
        problems.extend(bad)
        if rating is None:
            continue
        key = (rating.participant, values[time_col].strip())
        if key in seen:
            problems.append(
                f"{label} line {i}: duplicate rating of {rating.participant!r} at {time_col} "
                f"{key[1]!r} (first on line {seen[key]})"
            )
            continue
        seen[key] = i
        out.append(rating)
    return out, problems
