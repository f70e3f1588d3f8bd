"""The ``[[sensors]]`` entries: a sensor's kind, format, reader options, frames, its mounting
(identity, a rotation, estimated or a calibration posture) and its clock onto the vehicle timeline."""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from msdata.session.checker import _Checker, _Known
from msdata.session.model import (
    CLOCK_METHODS,
    CLOCK_SIGNALS,
    MOUNTING_ESTIMATE,
    SENSOR_KINDS,
    ClockSpec,
    Mounting,
    SensorSpec,
)
from msdata.session.paths import _check_format, _check_options
from msdata.session.wording import _hint, _show

if TYPE_CHECKING:
    from numpy.typing import NDArray


_SENSOR_KEYS = [
    "id",
    "kind",
    "format",
    "stream",
    "options",
    "rate_hz",
    "reference_frame",
    "sensor_axes",
    "vector_frame",
    "mounting",
    "clock",
]


def _parse_sensors(ck: _Checker, entries: list[Any], known: _Known) -> None:
    """The ``[[sensors]]`` into ``known``: the valid ones by id, the ids of the invalid ones apart."""
    for i, raw in enumerate(entries):
        spec = _parse_sensor(ck, raw, i)
        sid = raw.get("id") if isinstance(raw, dict) else None
        if isinstance(sid, str) and (sid in known.sensors or sid in known.bad_sensors) and spec is not None:
            ck.add(f"sensors[{i}]", f"duplicate sensor id {sid!r}")
            continue
        if spec is None:
            if isinstance(sid, str):
                known.bad_sensors.add(sid)
            continue
        known.sensors[spec.id] = spec


def _parse_sensor(ck: _Checker, raw: Any, i: int) -> SensorSpec | None:
    w = f"sensors[{i}]"
    if not isinstance(raw, dict):
        ck.add(w, f"expected a table, found {_show(raw)}")
        return None
    sid = ck.name(raw, "id", w)
    if sid:
        w = f"sensor {sid!r}"
    ck.keys(raw, w, _SENSOR_KEYS)
    kind = ck.get(raw, "kind", w, str, required=True, what="one of " + " / ".join(SENSOR_KINDS))
    if kind is not None and kind not in SENSOR_KINDS:
        ck.add(
            w,
            f"key 'kind': expected one of {' / '.join(SENSOR_KINDS)}, found {kind!r}"
            + _hint(kind, SENSOR_KINDS),
        )
        kind = None
    options = ck.get(raw, "options", w, dict, default={}, what="a table of reader options")
    mounting = _parse_mounting(ck, raw["mounting"], w) if "mounting" in raw else Mounting()
    clock = _parse_clock(ck, raw["clock"], w) if "clock" in raw else ClockSpec()
    if kind == "vehicle_imu" and clock is not None and clock.method != "shared":
        ck.add(
            f"{w}, clock",
            f"the vehicle IMU's clock is the reference timeline: expected 'shared', found {clock.method!r}",
        )
    ref = ck.choice(raw, "reference_frame", w, ["ENU", "NWU", "NED", "ZUP"], None)
    axes = ck.choice(raw, "sensor_axes", w, ["FLU", "FRD"], None)
    vframe = ck.choice(raw, "vector_frame", w, ["sensor", "earth"], None)
    rate = ck.number(raw, "rate_hz", w, None, positive=True)
    fmt = _check_format(ck, raw, w)
    if fmt:
        _check_options(ck, options, fmt, w)
    if sid is None or kind is None or mounting is None or clock is None or fmt is False:
        return None
    return SensorSpec(
        id=sid,
        kind=kind,
        format=fmt,
        stream=ck.get(raw, "stream", w, str),
        options=dict(options),
        rate_hz=rate,
        reference_frame=ref,
        sensor_axes=axes,
        vector_frame=vframe,
        mounting=mounting,
        clock=clock,
    )


def _parse_mounting(ck: _Checker, raw: Any, where: str) -> Mounting | None:
    """Parse a ``mounting`` value; ``None`` (and a problem) when invalid."""
    w = f"{where}, mounting"
    if isinstance(raw, str):
        return _mounting_word(ck, raw, w)
    if not isinstance(raw, dict):
        ck.add(w, f"expected a string or a table, found {_show(raw)}")
        return None
    if "calibration_s" in raw:
        return _parse_calibration(ck, raw, w)
    form = _mounting_form(ck, raw, w)
    if form is None:
        return None
    vals = raw[form]
    arr = _mounting_numbers(ck, vals, form, w)
    if arr is None:
        return None
    if form.startswith("quat"):
        return _mounting_quat(ck, raw, form, vals, arr, w)
    return _mounting_euler(ck, raw, vals, arr, w)


def _mounting_word(ck: _Checker, raw: str, w: str) -> Mounting | None:
    """``mounting = "identity"`` or ``"estimate"``."""
    if raw == "identity":
        return Mounting()
    if raw == MOUNTING_ESTIMATE:
        return Mounting(kind=MOUNTING_ESTIMATE, quat_xyzw=None, spec=MOUNTING_ESTIMATE)
    ck.add(
        w,
        f"expected 'identity', {MOUNTING_ESTIMATE!r} or a table with quat_wxyz / quat_xyzw / euler_deg, "
        f"found {raw!r}{_hint(raw, ['identity', MOUNTING_ESTIMATE])}",
    )
    return None


def _mounting_form(ck: _Checker, raw: Mapping[str, Any], w: str) -> str | None:
    """The one rotation form a mounting table gives (``quat_wxyz``, ``quat_xyzw`` or ``euler_deg``)."""
    forms = [k for k in ("quat_wxyz", "quat_xyzw", "euler_deg") if k in raw]
    ck.keys(raw, w, ["quat_wxyz", "quat_xyzw", "euler_deg", "sequence", "calibration_s"])
    if len(forms) != 1:
        ck.add(
            w,
            "give exactly one of quat_wxyz = [w, x, y, z], quat_xyzw = [x, y, z, w] or "
            f"euler_deg = [...] with sequence = '...'; found {forms or 'none'}",
        )
        return None
    return forms[0]


def _mounting_numbers(ck: _Checker, vals: Any, form: str, w: str) -> NDArray[np.float64] | None:
    """The components of a rotation form: a list of finite numbers."""
    if not isinstance(vals, list) or not all(
        isinstance(v, int | float) and not isinstance(v, bool) for v in vals
    ):
        ck.add(w, f"{form}: expected a list of numbers, found {_show(vals)}")
        return None
    arr = np.asarray(vals, dtype=np.float64)
    if not np.all(np.isfinite(arr)):
        ck.add(w, f"{form}: expected finite numbers, found {vals!r}")
        return None
    return arr


def _mounting_quat(
    ck: _Checker, raw: Mapping[str, Any], form: str, vals: list[Any], arr: NDArray[np.float64], w: str
) -> Mounting | None:
    """``quat_wxyz = [w, x, y, z]`` or ``quat_xyzw = [x, y, z, w]``: a unit quaternion (within 1 %),
    normalised as ``Rotation.from_quat`` does (:func:`msdata._quat.normalized`)."""
    from msdata import _quat

    if "sequence" in raw:
        ck.add(w, "'sequence' only goes with euler_deg")
    if arr.size != 4:
        ck.add(w, f"{form}: expected 4 components, found {arr.size}")
        return None
    norm = float(np.linalg.norm(arr))
    if norm == 0.0 or abs(norm - 1.0) > 0.01:
        ck.add(w, f"{form}: expected a unit quaternion (norm within 1 % of 1), found norm {norm:.6g}")
        return None
    xyzw = arr[[1, 2, 3, 0]] if form == "quat_wxyz" else arr
    q = _quat.normalized((xyzw / norm)[None, :])[0]
    return Mounting(kind="rotation", quat_xyzw=_quat_tuple(q), spec=f"{form} = {vals!r}")


def _mounting_euler(
    ck: _Checker, raw: Mapping[str, Any], vals: list[Any], arr: NDArray[np.float64], w: str
) -> Mounting | None:
    """``euler_deg = [...]`` with an explicit ``sequence`` (``"xyz"`` extrinsic, ``"ZYX"`` intrinsic); the
    quaternion as SciPy's ``Rotation.from_euler`` gives it (:func:`msdata._quat.from_euler_deg`)."""
    from msdata import _quat

    seq = raw.get("sequence")
    if not isinstance(seq, str):
        ck.add(
            w,
            "euler_deg needs an explicit sequence, e.g. sequence = 'xyz' (extrinsic) or 'ZYX' "
            f"(intrinsic); found {_show(seq) if seq is not None else 'none'}",
        )
        return None
    if not re.fullmatch(r"[xyz]{1,3}|[XYZ]{1,3}", seq):
        ck.add(w, f"sequence: expected 1-3 axes, all of 'xyz' or all of 'XYZ', found {seq!r}")
        return None
    if arr.size != len(seq):
        ck.add(w, f"euler_deg: sequence {seq!r} needs {len(seq)} angles, found {arr.size}")
        return None
    try:
        q = _quat.from_euler_deg(seq, arr.tolist())
    except ValueError as err:
        ck.add(w, f"invalid Euler rotation: {err}")
        return None
    return Mounting(
        kind="rotation", quat_xyzw=_quat_tuple(q), spec=f"euler_deg = {vals!r}, sequence = {seq!r}"
    )


def _parse_calibration(ck: _Checker, raw: Mapping[str, Any], w: str) -> Mounting | None:
    """``mounting = { calibration_s = [start_s, end_s] }``: a declared calibration posture."""
    ck.keys(raw, w, ["calibration_s"])
    span = _parse_span(ck, raw["calibration_s"], f"{w}, calibration_s")
    if span is None:
        return None
    return Mounting(
        kind="calibration", quat_xyzw=None, spec=f"calibration_s = {list(span)!r}", calibration_s=span
    )


def _parse_span(ck: _Checker, raw: Any, where: str) -> tuple[float, float] | None:
    """``[start_s, end_s]`` (or a table ``{ start_s, end_s }``) with start < end, seconds."""
    if isinstance(raw, dict):
        ck.keys(raw, where, ["start_s", "end_s"])
        a = ck.number(raw, "start_s", where, None, required=True)
        b = ck.number(raw, "end_s", where, None, required=True)
    elif (
        isinstance(raw, list)
        and len(raw) == 2
        and all(isinstance(v, int | float) and not isinstance(v, bool) for v in raw)
    ):
        a, b = raw
    else:
        ck.add(where, f"expected [start_s, end_s] or {{ start_s, end_s }} in seconds, found {_show(raw)}")
        return None
    if a is None or b is None:
        return None
    if not (math.isfinite(float(a)) and math.isfinite(float(b))) or float(b) <= float(a):
        ck.add(where, f"expected finite start_s < end_s, found {a!r}, {b!r}")
        return None
    return (float(a), float(b))


def _quat_tuple(q: Any) -> tuple[float, float, float, float]:
    a = np.asarray(q, dtype=np.float64).reshape(4)
    return (float(a[0]), float(a[1]), float(a[2]), float(a[3]))


_CLOCK_KEYS = {
    "shared": ["method"],
    "known": ["method", "offset_s", "drift_ppm"],
    "start": ["method", "offset_s"],
    "xcorr": [
        "method",
        "signal",
        "initial",
        "initial_offset_s",
        "max_lag_s",
        "drift",
        "window_s",
        "min_quality",
    ],
}


def _parse_clock(ck: _Checker, raw: Any, where: str) -> ClockSpec | None:
    w = f"{where}, clock"
    if isinstance(raw, str):
        if raw in ("shared", "start", "xcorr"):
            return ClockSpec(method=raw)  # type: ignore[arg-type]
        ck.add(w, f"expected 'shared', 'start', 'xcorr' or a table, found {raw!r}{_hint(raw, CLOCK_METHODS)}")
        return None
    if not isinstance(raw, dict):
        ck.add(w, f"expected a string or a table, found {_show(raw)}")
        return None
    method = raw.get("method", "known" if ("offset_s" in raw or "drift_ppm" in raw) else None)
    if method not in CLOCK_METHODS:
        ck.add(
            w,
            f"key 'method': expected one of {' / '.join(map(repr, CLOCK_METHODS))}, found "
            f"{method!r}{_hint(str(method), CLOCK_METHODS)}",
        )
        return None
    ck.keys(raw, w, _CLOCK_KEYS[method])
    if method == "shared":
        return ClockSpec()
    if method == "known":
        off = ck.number(raw, "offset_s", w, 0.0)
        ppm = ck.number(raw, "drift_ppm", w, 0.0)
        return ClockSpec(method="known", offset_s=float(off or 0.0), drift_ppm=float(ppm or 0.0))
    if method == "start":
        return ClockSpec(method="start", offset_s=float(ck.number(raw, "offset_s", w, 0.0) or 0.0))
    drift_raw = raw.get("drift", "auto")
    drift: bool | None
    if drift_raw == "auto":
        drift = None
    elif isinstance(drift_raw, bool):
        drift = drift_raw
    else:
        ck.add(w, f"key 'drift': expected true, false or 'auto', found {_show(drift_raw)}")
        drift = None
    quality = ck.number(raw, "min_quality", w, 0.5)
    if quality is not None and not 0.0 <= quality <= 1.0:
        ck.add(w, f"key 'min_quality': expected a number in [0, 1], found {quality!r}")
        quality = 0.5
    return ClockSpec(
        method="xcorr",
        signal=ck.choice(raw, "signal", w, list(CLOCK_SIGNALS), "auto"),
        initial=ck.choice(raw, "initial", w, ["shared", "start"], "shared"),
        offset_s=float(ck.number(raw, "initial_offset_s", w, 0.0) or 0.0),
        max_lag_s=float(ck.number(raw, "max_lag_s", w, 10.0, positive=True) or 10.0),
        drift=drift,
        window_s=float(ck.number(raw, "window_s", w, 60.0, positive=True) or 60.0),
        min_quality=float(0.5 if quality is None else quality),
    )
