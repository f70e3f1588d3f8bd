"""Column maps guessed from a CSV header for ``msdata init``: the layouts real loggers write
(``docs/importers.md``, "Phone loggers and CAN exports"), for files no reader recognises on its own.

- **one file per sensor** (an Android app: ``time`` in UNIX ns, ``seconds_elapsed``, ``z, y, x``): the
  quantity from the file name (``TotalAcceleration``, ``Gyroscope``, ``Magnetometer``, ``Orientation``
  with ``qw, qx, qy, qz``, ``Location`` with ``speed`` / ``bearing``), an acceleration with gravity told
  from one without (linear acceleration, not specific force) by its magnitude;
- **CAN exports** (longitudinal and lateral acceleration, yaw rate, speed; a date-time and an elapsed
  seconds column).

Every guess is returned with the reason, to be written as a ``CONFIRM`` comment; a date-time column
without a zone is a question for the user (``timezone``). Names only, no science.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["DOCS", "Guess", "guess_layout"]

DOCS = {
    "layouts": "docs/importers.md#phone-loggers-and-can-exports-layouts-and-sign-conventions",
    "columns": "docs/importers.md#the-column-map-toml-format",
    "presets": "docs/importers.md#presets",
    "ahrs": "docs/importers.md#orientation-from-acc--gyro",
    "sources": "docs/session.md#110-real-world-logs-roles-from-several-sources-heads-rigid-with-the-car",
}
"""The doc sections ``msdata init`` points to for what it cannot decide."""

G = 9.80665
_ZONE = re.compile(r"(Z|[+-]\d\d:?\d\d)$")
_AXIS = re.compile(r"^(?P<pre>.*?)[ _.-]?(?P<ax>[xyzw])(?:[ _]?\(.*\))?$", re.I)
_FILE_WORDS = (  # (source, words in the file name), first match
    ("linear", ("linear", "useracc", "user_acc", "withoutgravity")),
    ("gravity", ("gravity",)),
    ("orientation", ("orient", "rotationvector", "quat", "attitude", "game")),
    ("gyr", ("gyr", "rotationrate", "angular")),
    ("mag", ("magnet", "mag", "compass")),
    ("acc", ("totalacc", "accel", "acc", "imu")),
    ("location", ("location", "gps", "gnss")),
)


@dataclass
class Guess:
    """A file's guessed layout: flat options of the ``columns`` reader, each with its reason.

    Attributes
    ----------
    source
        What the file provides: ``acc``, ``gyr``, ``orientation``, ``mag``, ``location``, ``can``, or
        ``linear`` / ``gravity`` (not specific force: not used).
    options
        Flat options for :func:`msdata.load` (``time``, ``acc``, ``acc_unit``, ...).
    reasons
        Option key → why it was guessed (a ``CONFIRM`` comment).
    questions
        Option key → (an example value, the question): what only the user knows (``timezone``).
    earth_axes
        Gravity lies on the file's z throughout: earth axes (or a phone lying flat).
    """

    source: str
    options: dict[str, Any] = field(default_factory=dict)
    reasons: dict[str, str] = field(default_factory=dict)
    questions: dict[str, tuple[str, str]] = field(default_factory=dict)
    earth_axes: bool = False

    def set(self, key: str, value: Any, reason: str) -> None:
        self.options[key], self.reasons[key] = value, reason


def _table(path: Path) -> Any:
    """The first 3000 rows of ``path`` as a pandas frame (delimiter sniffed), or ``None``."""
    import pandas as pd

    try:
        frame = pd.read_csv(path, sep=None, engine="python", nrows=3000, comment="#")
    except (OSError, ValueError, UnicodeDecodeError, pd.errors.ParserError):
        return None
    return frame if frame.shape[1] >= 2 and len(frame) >= 2 else None


def _file_source(path: Path) -> str | None:
    stem = re.sub(r"[^a-z]", "", path.stem.lower())
    return next((src for src, words in _FILE_WORDS if any(w in stem for w in words)), None)


def _time(frame: Any, g: Guess) -> bool:
    """The time columns of ``frame`` into ``g``: a date-time or numeric time, an elapsed fine clock."""
    names = {str(c).lower(): str(c) for c in frame.columns}
    fine = next(
        (names[n] for n in ("seconds_elapsed", "seconds", "elapsed", "elapsed_s") if n in names), None
    )
    col = next((str(c) for c in frame.columns if "time" in str(c).lower() and str(c) != fine), fine)
    if col is None:
        return False
    cell = frame[col].dropna()
    if cell.empty:
        return False
    first = cell.iloc[0]
    if isinstance(first, str):
        g.set("time", col, f"date-times ({first!r})")
        g.set("time_unit", "datetime", "the cells are date-time strings")
        if fine and fine != col:
            g.set("time_fine", fine, "elapsed seconds refining the date-times")
        if not _ZONE.search(first.strip()):
            g.questions["timezone"] = ("Europe/Berlin", "the date-times carry no zone: the logger's zone")
        return True
    big = float(np.nanmedian(np.abs(cell.to_numpy(dtype=float))))
    unit = "ns" if big > 1e17 else "us" if big > 1e14 else "ms" if big > 1e11 else "s"
    g.set("time", col, "the time column")
    g.set("time_unit", unit, f"from the magnitude of its values ({big:.4g})")
    return True


def _vectors(frame: Any) -> dict[str, dict[str, str]]:
    """Axis columns by prefix: ``{"": {"x": "x", ...}, "acc": {"x": "accX", ...}}``."""
    out: dict[str, dict[str, str]] = {}
    for c in map(str, frame.columns):
        m = _AXIS.match(c)
        if m and frame[c].dtype.kind in "fi":
            out.setdefault(m["pre"].lower().strip(" _.-"), {})[m["ax"].lower()] = c
    return out


def _unit(name: str, source: str) -> tuple[str, str] | None:
    low = name.lower()
    if source == "acc":
        if re.search(r"\(g\)|\bgs?\b|_g$", low):
            return "g", f"'{name}' says g"
        if "m/s" in low or "ms2" in low:
            return "m/s2", f"'{name}' says m/s²"
    if source == "gyr":
        if "deg" in low or "dps" in low:
            return "deg/s", f"'{name}' says deg/s"
        if "rad" in low:
            return "rad/s", f"'{name}' says rad/s"
    return None


def _norms(frame: Any, cols: list[str]) -> Any:
    return np.linalg.norm(frame[cols].to_numpy(dtype=float), axis=1)


def _acc(frame: Any, cols: list[str], g: Guess, src: str) -> None:
    """An acceleration file: with gravity (specific force, ``acc``) or without (``linear``), its unit,
    and whether gravity lies on its z throughout (earth axes)."""
    stated = _unit(cols[0], "acc")
    mean = np.nanmean(frame[cols].to_numpy(dtype=float), axis=0)
    n = float(np.linalg.norm(mean))  # gravity persists in the mean, a car's own acceleration does not
    in_g = (stated is not None and stated[0] == "g") or (stated is None and 0.5 < n < 1.5)
    if src == "acc" and (n * G if in_g else n) < 3.0:
        g.source = "linear"
        g.reasons["source"] = f"its mean vector is {n:.2f} m/s² long: without gravity"
        return
    g.source = src
    g.set("acc", cols, "the file's axis columns, by name")
    if stated:
        g.set("acc_unit", stated[0], stated[1])
    elif in_g:
        g.set("acc_unit", "g", f"its mean vector is {n:.3g} long: g")
    g.earth_axes = bool(abs(mean[2]) > np.cos(np.radians(3.0)) * n)


def _per_sensor(path: Path, frame: Any) -> Guess | None:
    """One file per sensor (Android-like): its quantity from the file name or the columns' prefix."""
    groups = _vectors(frame)
    quat = next((v for k, v in groups.items() if set(v) == set("wxyz")), None)
    names = {str(c).lower(): str(c) for c in frame.columns}
    if quat is not None:
        g = Guess("orientation")
        g.set("quat", [quat[a] for a in "wxyz"], "the quaternion columns (w, x, y, z)")
        return g
    pre, axes = next(((k, v) for k, v in groups.items() if set("xyz") <= set(v)), ("", {}))
    if axes:
        src = _file_source(path) or _file_source(Path(pre or "none"))
        cols = [axes[a] for a in "xyz"]
        if src in ("acc", "linear", "gravity"):
            g = Guess(src)
            _acc(frame, cols, g, src)
            return g
        if src == "gyr":
            g = Guess("gyr")
            g.set("gyr", cols, "the file's axis columns, by name")
            stated = _unit(cols[0], "gyr")
            peak = float(np.nanpercentile(_norms(frame, cols), 99))
            unit = stated or (("deg/s", f"99 % of |ω| below {peak:.3g}: deg/s") if peak > 4.0 else None)
            if unit:
                g.set("gyr_unit", *unit)
            return g
        if src == "mag":
            g = Guess("mag")
            g.set("extras", {f"mag_{a}": axes[a] for a in "xyz"}, "magnetometer axes as extras mag_x/y/z")
            return g
    if "speed" in names:
        g = Guess("location")
        ex = {"speed": {"column": names["speed"], "unit": "m/s"}}
        for key in ("bearing", "course"):
            if key in names:
                ex[key] = {"column": names[key], "unit": "deg"}
        g.set("extras", ex, "speed (m/s) and course (degrees clockwise from north)")
        return g
    return None


def _named(frame: Any, *words: str, without: tuple[str, ...] = ()) -> str | None:
    """The first numeric column whose name holds one of ``words`` and none of ``without``."""
    for c in map(str, frame.columns):
        low = c.lower()
        if (
            frame[c].dtype.kind in "fi"
            and any(w in low for w in words)
            and not any(w in low for w in without)
        ):
            return c
    return None


def _can(frame: Any) -> Guess | None:
    """A CAN export: lateral and longitudinal acceleration, a yaw rate, a speed."""
    lat = _named(frame, "lateral", "lat acc", "lat_acc")
    lon = _named(
        frame, "longitudinal", "long acc", "acceleration", "accel", without=("lat", "pedal", "throttle")
    )
    yaw = _named(frame, "yaw rate", "yawrate", "yaw_rate")
    speed = _named(frame, "speed", "velocity", without=("wheel speed fl", "engine"))
    if lat is None or (lon is None and yaw is None and speed is None):
        return None
    g = Guess("can")
    vert = _named(frame, "vertical")
    g.set(
        "acc",
        [lon or "", f"-{lat}", vert or ""],
        f"x {lon or 'not recorded'}; y = -{lat}: CAN lateral acceleration is positive to the right "
        "(check with a left turn: a_y > 0)" + ("" if vert else "; z not recorded"),
    )
    stated = _unit(lat, "acc")
    peak = float(np.nanpercentile(np.abs(frame[lat].to_numpy(dtype=float)), 99))
    unit = stated or (
        ("g", f"99 % of |{lat}| below {peak:.3g}: g") if peak < 2.0 else ("m/s2", "m/s² assumed")
    )
    g.set("acc_unit", *unit)
    if yaw:
        g.set(
            "gyr", ["", "", yaw], f"{yaw} as the rate about z (positive left; negate a rate positive right)"
        )
        g.set("gyr_unit", *(_unit(yaw, "gyr") or ("deg/s", "deg/s assumed (CAN yaw rates usually are)")))
    if speed:
        low = speed.lower()
        unit_s = "mph" if "mph" in low else "km/h" if "km" in low or "kph" in low else "m/s"
        g.set("extras", {"speed": {"column": speed, "unit": unit_s}}, f"{speed} as the speed ({unit_s})")
    return g


def guess_layout(path: Path) -> Guess | None:
    """The layout of a CSV no reader recognises (a CAN export, one file of a per-sensor phone log),
    or ``None`` when its columns fit none."""
    frame = _table(path)
    if frame is None:
        return None
    g = _can(frame) or _per_sensor(path, frame)
    if g is None or not _time(frame, g):
        return None
    return g
