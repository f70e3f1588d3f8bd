"""A user's own exposure data for ``msdata validate --data FILE``: read, checked, turned into stimuli.

One CSV file, one row per observation (incidence files) or per subject (time-to-event files); lines
starting with ``#`` and blank lines are ignored; the first other line is the header. Columns (units in
the names; the full table is in ``docs/validation.md``, "Your own data"):

condition-level (repeated on every row of a condition, one value per condition)
    ``condition`` (label, required), ``duration_min`` (exposure, min, > 0, required), ``n`` (subjects,
    integer ≥ 1; required for incidence files, for time-to-event files optional and then equal to the
    condition's rows), and either a sine, ``axis`` (``x`` fore-aft, ``y`` lateral, ``z`` vertical, head
    axes), ``freq_hz`` (> 0) and ``a_rms_g`` or ``a_rms_m_s2`` (RMS acceleration, ≥ 0), or a
    ``stimulus_file`` (a CSV relative to the data file: ``t_s``, ``f_x_m_s2``, ``f_y_m_s2``,
    ``f_z_m_s2`` and optionally ``omega_x_rad_s``, ``omega_y_rad_s``, ``omega_z_rad_s``; head axes x
    forward, y left, z up; specific force, upright at rest (0, 0, 9.81)).
incidence
    ``incidence_pct`` (% of the condition's subjects with the event, 0–100) at the end of the exposure,
    or with ``t_min`` (min, 0 < t ≤ duration) at those times (a time course).
time to event
    ``time_min`` (min from the start, 0 ≤ t ≤ duration) and ``event`` (1 = the event happened at
    ``time_min``, 0 = censored there: dropped out or the exposure ended); optional ``subject``.

Sine stimulus of axis a with ω = 0: f(t) = g·e_z + √2·a_rms·sin(2π f t)·e_a m/s², g = 9.81 m/s², e_a the
unit vector of the axis in head axes (for ``z`` the formula of
:func:`~msdata.svc.stimuli.vertical_sine_stimuli`, equal to rounding).

Every problem of the file is collected; :class:`UserDataError` lists them all, one line each naming the
file, the line and column, what was expected and what was found.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from msdata.errors import FormatError, describe
from msdata.svc.human_data import MEAN_ABS_TO_RMS
from msdata.svc.stimuli import G_M_S2, Stimuli, make_stimuli
from msdata.svc.survival import KaplanMeier, kaplan_meier

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "COLUMNS",
    "UserCondition",
    "UserData",
    "UserDataError",
    "read_user_data",
    "user_stimuli",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

COLUMNS: dict[str, str] = {
    "condition": "condition label (text)",
    "axis": "x, y or z (head axes: fore-aft, lateral, vertical)",
    "freq_hz": "sine frequency, Hz, > 0",
    "a_rms_g": "RMS acceleration, g (9.81 m/s²), ≥ 0",
    "a_rms_m_s2": "RMS acceleration, m/s², ≥ 0",
    "stimulus_file": "CSV of t_s, f_x_m_s2, f_y_m_s2, f_z_m_s2 (+ omega_*_rad_s), relative to the data file",
    "duration_min": "exposure, min, > 0",
    "n": "subjects in the condition, integer ≥ 1",
    "incidence_pct": "observed incidence, %, 0–100",
    "t_min": "observation time of the incidence, min, 0 < t ≤ duration_min",
    "time_min": "time to the event or to censoring, min, 0 ≤ t ≤ duration_min",
    "event": "1 = event at time_min, 0 = censored at time_min",
    "subject": "subject label (text, not used)",
}
"""Every column a user data file may have, with its meaning and unit."""

_CONDITION_LEVEL = ("axis", "freq_hz", "a_rms_g", "a_rms_m_s2", "stimulus_file", "duration_min", "n")
_STIM_FORCE = ("f_x_m_s2", "f_y_m_s2", "f_z_m_s2")
_STIM_OMEGA = ("omega_x_rad_s", "omega_y_rad_s", "omega_z_rad_s")
_AXES = {"x": 0, "y": 1, "z": 2}


class _Invalid:
    """The value of a cell whose problem is already reported (left out of every later check)."""


_INVALID = _Invalid()


class UserDataError(FormatError):
    """A user data file has problems; ``problems`` lists every one (one line each)."""

    def __init__(self, path: str | os.PathLike[str], problems: list[str]) -> None:
        self.problems = list(problems)
        self.path = path
        k = len(self.problems)
        head = (
            f"{path}: {k} problem{'s' if k != 1 else ''} in the user data file (format: docs/validation.md, "
            "'Your own data')"
        )
        super().__init__(head + "\n" + "\n".join(f"  - {p}" for p in self.problems))


@dataclass(frozen=True, eq=False)
class UserCondition:
    """One condition of a user data file (SI units inside).

    Attributes
    ----------
    label
        The ``condition`` text.
    axis
        ``"x"``, ``"y"``, ``"z"`` for a sine, ``None`` for a stimulus file.
    freq_hz, a_rms_m_s2
        Sine frequency (Hz) and RMS acceleration (m/s²); NaN for a stimulus file.
    stimulus_file
        The stimulus file's path, or ``None``.
    duration_s
        Exposure, s.
    n
        Subjects in the condition (for later binomial weights; for time-to-event files the rows).
    obs_time_s, observed_pct
        Incidence files: observation times, s, and incidences, % (empty for time-to-event files).
    time_s, event
        Time-to-event files: each subject's time, s, and whether it is an event (else censored).
    stimulus
        A stimulus file's ``(t_s, f_m_s2 (n, 3), omega_rad_s (n, 3))``, or ``None``.
    """

    label: str
    axis: str | None
    freq_hz: float
    a_rms_m_s2: float
    stimulus_file: Path | None
    duration_s: float
    n: int
    obs_time_s: FloatArray
    observed_pct: FloatArray
    time_s: FloatArray
    event: BoolArray
    stimulus: tuple[FloatArray, FloatArray, FloatArray] | None = None

    @property
    def a_rms_g(self) -> float:
        """RMS acceleration in g (NaN for a stimulus file)."""
        return self.a_rms_m_s2 / G_M_S2

    def kaplan_meier(self) -> KaplanMeier:
        """The Kaplan–Meier estimate of this condition's subjects (times in s)."""
        return kaplan_meier(self.time_s, self.event)


@dataclass(frozen=True, eq=False)
class UserData:
    """A checked user data file (:func:`read_user_data`).

    Attributes
    ----------
    name
        Dataset name: the file's stem (``heave_tte.csv`` → ``heave_tte``).
    path
        The file.
    kind
        ``"end"`` (incidence at the end), ``"time_course"`` (incidence at ``t_min``) or
        ``"time_to_event"``.
    conditions
        The conditions in the order of their first row.
    """

    name: str
    path: Path
    kind: str
    conditions: tuple[UserCondition, ...]

    @property
    def title(self) -> str:
        """One-line description (for tables and figures)."""
        what = {
            "end": "incidence at the end",
            "time_course": "incidence over time",
            "time_to_event": "times to an event, Kaplan–Meier",
        }[self.kind]
        n = sum(c.n for c in self.conditions)
        return f"{self.path.name}: {what}, {len(self.conditions)} conditions, {n} subjects"

    def observations(self) -> pd.DataFrame:
        """One row per observation, the columns of :func:`~msdata.svc.human_data.load_observations`
        plus ``axis`` and ``n``. For a time-to-event file the observations are the Kaplan–Meier
        cumulative incidence 100·(1 − Ŝ(t_j)) at the condition's distinct event times t_j."""
        import pandas as pd

        rows: list[dict[str, Any]] = []
        for c in self.conditions:
            if self.kind == "time_to_event":
                km = c.kaplan_meier()
                times, values = km.times, km.incidence_pct()
            else:
                times, values = c.obs_time_s, c.observed_pct
            rows.extend(
                {
                    "dataset": self.name,
                    "condition": c.label,
                    "freq_hz": c.freq_hz,
                    "a_rms_g": c.a_rms_g,
                    "a_mean_abs_g": c.a_rms_g / MEAN_ABS_TO_RMS,
                    "t_min": float(t) / 60.0,
                    "observed_pct": float(v),
                    "axis": c.axis if c.axis is not None else "file",
                    "n": c.n,
                }
                for t, v in zip(times, values, strict=True)
            )
        cols = ["dataset", "condition", "freq_hz", "a_rms_g", "a_mean_abs_g", "t_min", "observed_pct"]
        return pd.DataFrame(rows, columns=[*cols, "axis", "n"])


# ------------------------------------------------------------------------------------------ reading


@dataclass
class _Reader:
    """Collects the problems of one file."""

    path: Path
    problems: list[str] = dataclasses.field(default_factory=list)

    def add(self, what: str, *, line: int | None = None, column: str | None = None, **kw: str) -> None:
        where = f"line {line}: {what}" if line is not None else what
        self.problems.append(describe(where, file=self.path, field=column, **kw))

    def number(self, text: str, line: int, column: str, *, low: float, high: float, what: str) -> float:
        try:
            v = float(text)
        except ValueError:
            v = math.nan
        if not (math.isfinite(v) and low <= v <= high):
            self.add("invalid value", line=line, column=column, expected=what, found=repr(text))
            return math.nan
        return v


def _read_rows(rd: _Reader) -> tuple[list[str], list[tuple[int, list[str]]]]:
    """Header and (line number, cells) of the data rows; nothing when the file cannot be read."""
    try:
        text = rd.path.read_bytes().decode("utf-8-sig")
    except FileNotFoundError:
        rd.add("no such file", expected="an existing CSV file")
        return [], []
    except OSError as err:
        rd.add("cannot read the file", found=str(err.strerror or err))
        return [], []
    except UnicodeDecodeError as err:
        line = err.object[: err.start].count(b"\n") + 1
        found = f"byte 0x{err.object[err.start]:02x}"
        rd.add("not UTF-8 text", line=line, expected="a UTF-8 CSV file", found=found)
        return [], []
    lines = [
        (i + 1, s) for i, s in enumerate(text.splitlines()) if s.strip() and not s.lstrip().startswith("#")
    ]
    if not lines:
        rd.add("empty file", expected="a header line and data rows")
        return [], []
    parsed = [
        (i, [c.strip() for c in cells])
        for i, cells in zip((i for i, _ in lines), csv.reader(s for _, s in lines), strict=False)
    ]
    header = parsed[0][1]
    if len(parsed) == 1:
        rd.add(
            "no data rows", line=parsed[0][0], expected="data rows after the header", found="only the header"
        )
    return header, parsed[1:]


def _check_header(rd: _Reader, header: list[str]) -> str | None:
    """The file's kind from its header, or ``None`` after adding every header problem."""
    cols = set(header)
    dup = sorted({c for c in header if header.count(c) > 1})
    if dup:
        rd.add("repeated columns", expected="each column once", found=", ".join(dup))
    unknown = [c for c in header if c not in COLUMNS]
    if unknown:
        rd.add(
            "unknown columns",
            expected="columns among " + ", ".join(COLUMNS),
            found=", ".join(repr(c) for c in unknown),
        )
    n0 = len(rd.problems)  # the problems above do not stop the rows' checks
    for need in ("condition", "duration_min"):
        if need not in cols:
            rd.add("missing column", column=need, expected=COLUMNS[need], found="no such column")
    sine = {"axis", "freq_hz"} & cols or {"a_rms_g", "a_rms_m_s2"} & cols
    if {"a_rms_g", "a_rms_m_s2"} <= cols:
        rd.add("two acceleration columns", column="a_rms_g", expected="a_rms_g or a_rms_m_s2", found="both")
    if sine:
        for need in ("axis", "freq_hz"):
            if need not in cols:
                rd.add("missing column", column=need, expected=COLUMNS[need], found="no such column")
        if not {"a_rms_g", "a_rms_m_s2"} & cols:
            rd.add("missing column", column="a_rms_g", expected="a_rms_g or a_rms_m_s2", found="neither")
    elif "stimulus_file" not in cols:
        rd.add(
            "no stimulus",
            expected="axis, freq_hz and a_rms_g (or a_rms_m_s2) for a sine, or stimulus_file",
            found="none of them",
        )
    kind = _kind(rd, cols)
    return kind if len(rd.problems) == n0 else None


def _kind(rd: _Reader, cols: set[str]) -> str | None:
    tte = {"time_min", "event"} & cols
    if "incidence_pct" in cols and tte:
        rd.add(
            "two kinds of observation",
            expected="incidence_pct (+ t_min) or time_min and event, one kind per file",
            found="both",
        )
        return None
    if tte:
        if tte != {"time_min", "event"}:
            missing = ({"time_min", "event"} - tte).pop()
            rd.add("missing column", column=missing, expected=COLUMNS[missing], found="no such column")
        if "t_min" in cols:
            rd.add("t_min in a time-to-event file", column="t_min", expected="time_min and event only")
        return "time_to_event"
    if "incidence_pct" not in cols:
        rd.add(
            "no observations",
            expected="incidence_pct (+ t_min) or time_min and event",
            found="neither",
        )
        return None
    if "n" not in cols:
        rd.add("missing column", column="n", expected=COLUMNS["n"], found="no such column")
    return "time_course" if "t_min" in cols else "end"


_LIMITS: dict[str, tuple[float, float, str]] = {
    "freq_hz": (1e-12, math.inf, "a frequency > 0 Hz"),
    "a_rms_g": (0.0, math.inf, "an RMS acceleration ≥ 0 g"),
    "a_rms_m_s2": (0.0, math.inf, "an RMS acceleration ≥ 0 m/s²"),
    "duration_min": (1e-12, math.inf, "a duration > 0 min"),
    "n": (1.0, math.inf, "an integer ≥ 1"),
    "incidence_pct": (0.0, 100.0, "a percentage in [0, 100]"),
    "t_min": (1e-12, math.inf, "a time > 0 min"),
    "time_min": (0.0, math.inf, "a time ≥ 0 min"),
    "event": (0.0, 1.0, "1 (event) or 0 (censored)"),
}


def _parse_row(rd: _Reader, header: list[str], line: int, cells: list[str]) -> dict[str, Any] | None:
    """One row's values (numbers as floats, NaN where invalid) or ``None`` when its width is wrong."""
    if len(cells) != len(header):
        rd.add(
            "wrong number of fields",
            line=line,
            expected=f"{len(header)} (the header's)",
            found=str(len(cells)),
        )
        return None
    row: dict[str, Any] = {"line": line}
    for col, text in zip(header, cells, strict=True):
        if col in _LIMITS:
            if text == "" and col in ("freq_hz", "a_rms_g", "a_rms_m_s2", "n"):
                row[col] = math.nan
                continue
            low, high, what = _LIMITS[col]
            v = rd.number(text, line, col, low=low, high=high, what=what)
            if col in ("n", "event") and math.isfinite(v) and v != round(v):
                rd.add("invalid value", line=line, column=col, expected=what, found=repr(text))
                v = math.nan
            row[col] = v if math.isfinite(v) else _INVALID
        elif col == "axis":
            if text and text.lower() not in _AXES:
                rd.add("invalid value", line=line, column=col, expected=COLUMNS["axis"], found=repr(text))
                row[col] = _INVALID
            else:
                row[col] = text.lower() or None
        else:
            row[col] = text or None
    if not row.get("condition"):
        rd.add("empty condition label", line=line, column="condition", expected="a label", found="''")
    return row


def _condition_value(rd: _Reader, label: str, rows: list[dict[str, Any]], col: str) -> Any:
    """The one value of a condition-level column (a problem when the rows disagree)."""
    vals = [r.get(col) for r in rows if r.get(col) is not _INVALID]
    distinct = list(dict.fromkeys("" if isinstance(v, float) and math.isnan(v) else v for v in vals))
    if len(distinct) > 1:
        lines = ", ".join(str(r["line"]) for r in rows)
        rd.add(
            f"condition {label!r} has several values",
            column=col,
            expected="one value on every row of the condition (lines " + lines + ")",
            found=", ".join(repr(v) for v in distinct[:5]),
        )
    return vals[0] if vals else (_INVALID if rows and col in rows[0] else None)


def _num(v: Any) -> float:
    """A parsed cell as a float: NaN for an invalid (already reported) or missing value."""
    return float(v) if isinstance(v, float | int) else math.nan


def _sine_or_file(rd: _Reader, label: str, rows: list[dict[str, Any]], base: Path) -> dict[str, Any]:
    """axis, freq_hz, a_rms_m_s2, stimulus_file of a condition (NaN / None where not given)."""
    v = {c: _condition_value(rd, label, rows, c) for c in _CONDITION_LEVEL[:5]}
    a_g, a_si = v.get("a_rms_g"), v.get("a_rms_m_s2")
    a: Any = a_si
    if a_si is None or (isinstance(a_si, float) and math.isnan(a_si)):
        a = a_g * G_M_S2 if isinstance(a_g, float) else a_g
    sine = {"axis": v.get("axis"), "freq_hz": v.get("freq_hz"), "a_rms": a}
    given = [k for k, x in sine.items() if x is not None and not (isinstance(x, float) and math.isnan(x))]
    line = rows[0]["line"]
    out: dict[str, Any] = {"axis": None, "freq_hz": math.nan, "a_rms_m_s2": math.nan, "stimulus_file": None}
    if v.get("stimulus_file"):
        if given:
            rd.add(
                f"condition {label!r} has both a sine and a stimulus file",
                line=line,
                column="stimulus_file",
                expected="either axis/freq_hz/a_rms_* or stimulus_file",
                found="both",
            )
        out["stimulus_file"] = (base / str(v["stimulus_file"])).resolve()
        return out
    for k in ("axis", "freq_hz", "a_rms"):
        if k not in given:
            col = "a_rms_g" if k == "a_rms" else k
            rd.add(
                f"condition {label!r}: no {col}",
                line=line,
                column=col,
                expected=COLUMNS[col] + " (or a stimulus_file)",
                found="an empty cell",
            )
    axis = sine["axis"] if isinstance(sine["axis"], str) else None
    out.update(axis=axis, freq_hz=_num(sine["freq_hz"]), a_rms_m_s2=_num(a))
    return out


def _observations(
    rd: _Reader, kind: str, label: str, rows: list[dict[str, Any]], duration_min: float
) -> tuple[FloatArray, FloatArray, FloatArray, BoolArray]:
    """(obs_time_s, observed_pct, time_s, event) of a condition, with the kind's checks."""
    empty = np.empty(0)
    if kind == "end":
        if len(rows) > 1:
            rd.add(
                f"condition {label!r} has {len(rows)} incidence rows",
                line=rows[1]["line"],
                column="incidence_pct",
                expected="one row per condition (add a t_min column for incidences over time)",
                found=f"lines {', '.join(str(r['line']) for r in rows)}",
            )
        obs = np.array([_num(rows[0]["incidence_pct"])])
        return np.array([duration_min * 60.0]), obs, empty, empty.astype(bool)
    col = "t_min" if kind == "time_course" else "time_min"
    times = np.array([_num(r[col]) for r in rows], dtype=np.float64)
    for r, t in zip(rows, times, strict=True):
        if math.isfinite(duration_min) and t > duration_min:
            rd.add(
                "time after the end of the exposure",
                line=r["line"],
                column=col,
                expected=f"≤ duration_min = {duration_min:g} min",
                found=f"{t:g}",
            )
        if kind == "time_to_event" and t == 0 and r["event"] == 1:
            rd.add("event at time 0", line=r["line"], column=col, expected="an event time > 0 min", found="0")
    if kind == "time_course":
        seen: dict[float, int] = {}
        for r, t in zip(rows, times, strict=True):
            if t in seen:
                rd.add(
                    f"condition {label!r} has two incidences at t_min = {t:g}",
                    line=r["line"],
                    column="t_min",
                    expected="one per time",
                    found=f"also line {seen[t]}",
                )
            seen.setdefault(t, r["line"])
        obs = np.array([_num(r["incidence_pct"]) for r in rows], dtype=np.float64)
        return times * 60.0, obs, empty, empty.astype(bool)
    return empty, empty, times * 60.0, np.array([r["event"] == 1 for r in rows], dtype=bool)


def _condition(rd: _Reader, kind: str, label: str, rows: list[dict[str, Any]]) -> UserCondition:
    stim = _sine_or_file(rd, label, rows, rd.path.parent)
    duration_min = _num(_condition_value(rd, label, rows, "duration_min"))
    n_col = _num(_condition_value(rd, label, rows, "n"))
    obs_t, obs, t, ev = _observations(rd, kind, label, rows, duration_min)
    n = int(n_col) if math.isfinite(n_col) else 0
    if kind != "time_to_event" and not math.isfinite(n_col) and rows[0].get("n") is not _INVALID:
        rd.add(
            f"condition {label!r}: no n",
            line=rows[0]["line"],
            column="n",
            expected=COLUMNS["n"],
            found="an empty cell",
        )
    if kind == "time_to_event":
        if math.isfinite(n_col) and n != len(rows):
            rd.add(
                f"condition {label!r}: n does not match its subjects",
                line=rows[0]["line"],
                column="n",
                expected=f"{len(rows)} (one row per subject)",
                found=str(n),
            )
        n = len(rows)
    stimulus = None
    if stim["stimulus_file"] is not None:
        stimulus = _read_stimulus(rd, stim["stimulus_file"], duration_min * 60.0)
    return UserCondition(
        label=label,
        axis=stim["axis"],
        freq_hz=stim["freq_hz"],
        a_rms_m_s2=stim["a_rms_m_s2"],
        stimulus_file=stim["stimulus_file"],
        duration_s=duration_min * 60.0,
        n=n,
        obs_time_s=obs_t,
        observed_pct=obs,
        time_s=t,
        event=ev,
        stimulus=stimulus,
    )


def _read_stimulus(
    rd: _Reader, path: Path, duration_s: float
) -> tuple[FloatArray, FloatArray, FloatArray] | None:
    """A stimulus file's (t, f, ω), checked; its problems name the stimulus file."""
    sub = _Reader(path)
    header, rows = _read_rows(sub)
    cols = [*("t_s",), *_STIM_FORCE]
    missing = [c for c in cols if c not in header]
    omega = [c for c in _STIM_OMEGA if c in header]
    if header and (missing or 0 < len(omega) < 3):
        sub.add(
            "missing columns",
            expected="t_s, f_x_m_s2, f_y_m_s2, f_z_m_s2 (and all or none of omega_x/y/z_rad_s)",
            found="no " + ", ".join(missing + [c for c in _STIM_OMEGA if c not in header and omega]),
        )
    if sub.problems:
        rd.problems.extend(sub.problems)
        return None
    want = cols + (list(_STIM_OMEGA) if omega else [])
    idx = [header.index(c) for c in want]
    data = np.full((len(rows), len(want)), np.nan)
    for i, (line, cells) in enumerate(rows):
        if len(cells) != len(header):
            sub.add("wrong number of fields", line=line, expected=str(len(header)), found=str(len(cells)))
            continue
        for j, (k, c) in enumerate(zip(idx, want, strict=True)):
            data[i, j] = sub.number(cells[k], line, c, low=-math.inf, high=math.inf, what="a finite number")
        if len(sub.problems) >= 10:
            sub.add("more problems not listed", line=line, expected="fix the ones above first")
            break
    t = data[:, 0]
    if not sub.problems:
        if t.size < 2 or abs(t[0]) > 1e-6 or np.any(np.diff(t) <= 0):
            sub.add(
                "invalid times",
                column="t_s",
                expected="increasing times from 0 s",
                found=f"{t[:3].tolist()} …",
            )
        elif t[-1] < duration_s - 1e-6:
            sub.add(
                "stimulus shorter than the exposure",
                column="t_s",
                expected=f"times up to duration_min = {duration_s / 60:g} min ({duration_s:g} s)",
                found=f"last t_s = {t[-1]:g} s",
            )
    rd.problems.extend(sub.problems)
    if sub.problems:
        return None
    w = data[:, 4:7] if omega else np.zeros((t.size, 3))
    return t, data[:, 1:4], w


def read_user_data(path: str | os.PathLike[str]) -> UserData:
    """Read and check a user data file (module docstring; ``docs/validation.md``).

    Returns
    -------
    UserData

    Raises
    ------
    UserDataError
        Every problem of the file (and of its stimulus files), one line each.
    """
    p = Path(path)
    rd = _Reader(p)
    header, lines = _read_rows(rd)
    kind = _check_header(rd, header) if header else None
    if kind is None:
        raise UserDataError(p, rd.problems)
    rows = [r for line, cells in lines if (r := _parse_row(rd, header, line, cells)) is not None]
    groups: dict[str, list[dict[str, Any]]] = {}
    for r in rows:
        if r.get("condition"):
            groups.setdefault(str(r["condition"]), []).append(r)
    conds = tuple(_condition(rd, kind, label, grp) for label, grp in groups.items())
    if kind == "time_to_event" and conds and not any(c.event.any() for c in conds):
        rd.add("no events", column="event", expected="at least one 1 (an event) in the file", found="only 0")
    if rd.problems:
        raise UserDataError(p, rd.problems)
    return UserData(name=p.stem, path=p, kind=kind, conditions=conds)


# ---------------------------------------------------------------------------------------- stimuli


def _condition_force(c: UserCondition, t: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(f, ω) of a condition on the grid ``t`` (a stimulus file interpolated linearly; after its end the
    last sample is held, past the condition's exposure, where nothing is read)."""
    if c.stimulus is not None:
        ts, fs, ws = c.stimulus
        f = np.column_stack([np.interp(t, ts, fs[:, j]) for j in range(3)])
        w = np.column_stack([np.interp(t, ts, ws[:, j]) for j in range(3)])
        return f, w
    f = np.zeros((t.size, 3))
    f[:, 2] = G_M_S2
    f[:, _AXES[str(c.axis)]] += math.sqrt(2.0) * c.a_rms_m_s2 * np.sin(2.0 * np.pi * c.freq_hz * t)
    return f, np.zeros((t.size, 3))


def user_stimuli(
    data: UserData, *, dt_s: float = 0.01, obs_times_s: list[FloatArray] | None = None
) -> Stimuli:
    """The conditions of a user data file as one batch of stimuli.

    Parameters
    ----------
    data
        :func:`read_user_data`.
    dt_s
        Sample and integration step, s.
    obs_times_s
        Per condition the times the model is read at, s (default: the observations of
        :meth:`UserData.observations`, in its row order; a list may be empty).

    Returns
    -------
    Stimuli
        One grid 0 … the longest exposure; each condition from the rest equilibrium of its first sample
        (a sine starts at (0, 0, g)), ω = 0 for sines.
    """
    from msdata.svc.model import check_step

    step = check_step(dt_s)
    longest = max(c.duration_s for c in data.conditions)
    t = np.arange(round(longest / step) + 1, dtype=np.float64) * step
    forces = [_condition_force(c, t) for c in data.conditions]
    f = np.stack([x[0] for x in forces])
    sines = all(c.stimulus is None for c in data.conditions)
    omega = np.zeros((1, t.size, 3)) if sines else np.stack([x[1] for x in forces])
    labels = [c.label for c in data.conditions]
    stim = make_stimuli(t, f, omega, None, labels)
    if obs_times_s is None:
        obs = data.observations()
        where = {c.label: i for i, c in enumerate(data.conditions)}
        cond = np.array([where[x] for x in obs["condition"]], dtype=np.int64)
        times = obs["t_min"].to_numpy(dtype=np.float64) * 60.0
    else:
        cond = np.concatenate([np.full(len(x), i, dtype=np.int64) for i, x in enumerate(obs_times_s)])
        times = np.concatenate([np.asarray(x, dtype=np.float64) for x in obs_times_s])
    index = np.clip(np.rint(times / stim.dt_s).astype(np.int64), 0, t.size - 1)
    return dataclasses.replace(stim, obs_condition=cond, obs_index=index)
