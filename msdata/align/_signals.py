"""The shared signals a stream and the vehicle IMU both see (:data:`SIGNALS`): which one a pair of streams
can give (:func:`signal_problem`, :func:`choose_signal`) and its samples (:func:`shared_signal`)."""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from msdata import _quat
from msdata._arrays import finite_rows
from msdata.align._grid import FloatArray
from msdata.errors import DataQualityError, ParameterError, describe
from msdata.session.model import MOUNTING_ESTIMATE
from msdata.stream import Stream

_Z_UP = {"ENU": 1.0, "NWU": 1.0, "NED": -1.0, "ZUP": 1.0, "unknown": 1.0}
"""Sign of the reference frame's z axis with respect to "up"."""


Signal = Literal["yaw_rate", "acc", "a_y", "speed"]
SIGNALS: tuple[Signal, ...] = ("yaw_rate", "a_y", "speed", "acc")
"""The shared signals, in the order :func:`choose_signal` falls back through them."""


def _recorded(a: FloatArray | None) -> NDArray[np.bool_]:
    """Which of the three axes of ``a`` hold any value (all False for ``None``)."""
    if a is None:
        return np.zeros(3, dtype=bool)
    return np.asarray(~np.all(np.isnan(a), axis=0), dtype=bool)


def stream_speed(stream: Stream) -> FloatArray | None:
    """The speed channel of a stream, m/s (an extra named like ``speed``, or the norm of ``vel_e``/``vel_n``
    or ``vel_x``/``vel_y``), or ``None``. km/h and mph units are converted."""
    for k, v in stream.extras.items():
        if "speed" in k.lower():
            unit = stream.extras_units.get(k, "m/s").replace("_", "/").lower()
            scale = {"km/h": 1 / 3.6, "kmh": 1 / 3.6, "kph": 1 / 3.6, "mph": 0.44704}.get(unit, 1.0)
            return np.asarray(v) * scale
    names = {k.lower(): k for k in stream.extras}
    for a, b in (("vel_e", "vel_n"), ("vel_x", "vel_y")):
        if a in names and b in names:
            return np.hypot(np.asarray(stream.extras[names[a]]), np.asarray(stream.extras[names[b]]))
    return None


def provisional_left(stream: Stream) -> FloatArray | None:
    """A provisional left (vehicle +y) axis in the stream's sensor axes, for a sensor whose mounting is
    still to be estimated: the horizontal direction (perpendicular to the mean specific force, which
    points up) that best predicts the yaw rate (the least-squares regression of r on the horizontal
    specific force: ``a_y = v·r`` with v ≥ 0 fixes its sign, and the longitudinal part drops out even
    where speeding up or braking goes with turning). ``None`` without all three accelerometer and gyro
    axes, or without a yaw-rate signal."""
    if (
        stream.acc is None
        or stream.gyr is None
        or not (_recorded(stream.acc).all() and _recorded(stream.gyr).all())
    ):
        return None
    m = np.diag([1.0, -1.0, -1.0]) if stream.sensor_axes == "FRD" else np.eye(3)
    f, w = np.asarray(stream.acc) @ m.T, np.asarray(stream.gyr) @ m.T
    ok = finite_rows(f) & finite_rows(w)
    if ok.sum() < 10:
        return None
    up = f[ok].mean(axis=0)
    if not np.linalg.norm(up) > 1.0:
        return None
    u = up / np.linalg.norm(up)
    fh = f[ok] - np.outer(f[ok] @ u, u)
    r = w[ok] @ u
    d = fh - fh.mean(axis=0)
    c = np.linalg.pinv(d.T @ d / d.shape[0], rcond=1e-9) @ ((r - r.mean()) @ d / d.shape[0])
    c = c - (c @ u) * u
    n = float(np.linalg.norm(c))
    return None if not n > 0.0 else np.asarray(m.T @ (c / n), dtype=np.float64)


def to_estimate(body_from_sensor: Any) -> bool:
    """Whether ``body_from_sensor`` is a mounting still to be estimated
    (:data:`msdata.session.MOUNTING_ESTIMATE`) rather than a rotation or ``None``.

    Raises
    ------
    msdata.errors.ParameterError
        For any other text.
    """
    if not isinstance(body_from_sensor, str):
        return False
    if body_from_sensor != MOUNTING_ESTIMATE:
        raise ParameterError(
            describe(
                "unknown mounting",
                field="body_from_sensor",
                expected=f"a Rotation, None or {MOUNTING_ESTIMATE!r} (msdata.session.MOUNTING_ESTIMATE)",
                found=repr(body_from_sensor),
            )
        )
    return True


def lateral_basis(stream: Stream, body_from_sensor: Any) -> str:
    """How :func:`shared_signal` reads the lateral acceleration ``"a_y"`` of ``stream``: ``"mounting"``
    (through the given rotation), ``"yaw"`` (a mounting still to be estimated, :func:`to_estimate`: the
    provisional axis of :func:`provisional_left`) or ``"own"`` (the sensor's own y axis: ``None``, or a
    mounting to be estimated where there is no provisional axis)."""
    if to_estimate(body_from_sensor):
        return "yaw" if provisional_left(stream) is not None else "own"
    return "own" if body_from_sensor is None else "mounting"


def _lateral(stream: Stream, body_from_sensor: Any) -> FloatArray:
    """The y (left) component in body axes of sensor-axes vectors: ``body_from_sensor · flu_from_axes · v``
    (FRD axes turned into FLU first); for a mounting still to be estimated (:func:`to_estimate`) along
    :func:`provisional_left` when it exists;
    an unrecorded (NaN) axis counts only where it contributes."""
    acc = np.asarray(stream.acc)
    m = np.diag([1.0, -1.0, -1.0]) if stream.sensor_axes == "FRD" else np.eye(3)
    estimated = to_estimate(body_from_sensor)
    if body_from_sensor is not None and not estimated:
        m = np.asarray(body_from_sensor.as_matrix(), dtype=np.float64).reshape(3, 3) @ m
    left = provisional_left(stream) if estimated else None
    row = m[1] if left is None else left
    used = np.abs(row) > 1e-12
    return np.asarray(np.where(used, acc, 0.0) @ row, dtype=np.float64)


def signal_problem(stream: Stream, signal: Signal) -> str | None:
    """Why ``stream`` cannot give ``signal`` (``None`` when it can)."""
    if signal == "acc":
        rec = _recorded(stream.acc)
        if stream.acc is None:
            return "no acceleration"
        if not rec.all():
            return "acceleration axis " + ", ".join("xyz"[i] for i in np.flatnonzero(~rec)) + " not recorded"
        return None
    if signal == "a_y":
        return None if _recorded(stream.acc)[1] else "no lateral (y) acceleration"
    if signal == "speed":
        return None if stream_speed(stream) is not None else "no speed channel"
    if stream.quat is not None or _recorded(stream.gyr).any():
        return None
    return "neither orientation nor angular velocity"


def choose_signal(
    reference: Stream, stream: Stream, wanted: str, default: Signal | None = None
) -> tuple[Signal, str | None]:
    """The shared signal to cross-correlate: ``wanted`` unless it is ``"auto"``; for ``"auto"`` the
    ``default`` when both streams can give it, else the first of :data:`SIGNALS` both can give. Returns
    the signal and a note when ``"auto"`` had to fall back (``None`` otherwise)."""
    if wanted != "auto":
        return wanted, None  # type: ignore[return-value]
    order = ([default] if default else []) + [s for s in SIGNALS if s != default]
    for sig in order:
        if signal_problem(reference, sig) is None and signal_problem(stream, sig) is None:
            if default is None or sig == default:
                return sig, None
            why = signal_problem(reference, default) or signal_problem(stream, default)
            return sig, f"signal {default!r} unusable ({why}): cross-correlating {sig!r} instead"
    return default or "yaw_rate", None


def shared_signal(
    stream: Stream,
    signal: Signal,
    *,
    max_rate_hz: float | None = 25.0,
    body_from_sensor: Any = None,
) -> tuple[FloatArray, FloatArray]:
    """The mounting-independent signal a stream shares with the vehicle IMU, at its own samples.

    Parameters
    ----------
    stream
        Any stream (times on its own clock).
    signal
        ``"yaw_rate"``: angular rate about the earth vertical, rad/s (positive counter-clockwise seen
        from above). From the orientation when present: the space-frame increment
        ``rotvec(R_{k+1} R_k⁻¹)/Δt`` at the midpoints, z component (sign flipped for a z-down NED
        reference). Else from the gyro projected on the gravity direction (unit mean specific force,
        which points up in sensor axes), else the gyro z axis.
        ``"acc"``: the norm |f| of the specific force, m/s² (rotation-invariant; needs all three axes).
        ``"a_y"``: the lateral specific force, m/s²: the y component in body axes through
        ``body_from_sensor``; :data:`~msdata.session.MOUNTING_ESTIMATE` (a mounting still to be
        estimated): along the provisional
        left axis of :func:`provisional_left` (up from gravity, left from the yaw rate) when the stream
        has a gyro; otherwise the sensor's FLU y axis. For logs without vertical structure (a CAN
        export with a_x and a_y only).
        ``"speed"``: the speed channel, m/s (:func:`msdata.frames.vehicle_speed`).
    max_rate_hz
        The orientation-based yaw rate is computed over intervals of every k-th sample so that its
        rate is at most this (the mean rate over each interval, at its midpoint: a boxcar low-pass;
        enough for a cross-correlation low-passed at 5 Hz). ``None`` uses every sample.
    body_from_sensor
        A SciPy ``Rotation`` (the mounting, FLU sensor axes) for ``"a_y"``,
        :data:`~msdata.session.MOUNTING_ESTIMATE` or ``None``.

    Returns
    -------
    t, x
        Times (s, the stream's own axis) and values, shape (m,).
    """
    _check_signal(stream, signal)
    t = np.asarray(stream.t)
    if signal == "acc":
        return t, np.linalg.norm(np.asarray(stream.acc), axis=1)
    if signal == "a_y":
        return t, _lateral(stream, body_from_sensor)
    if signal == "speed":
        speed = stream_speed(stream)
        assert speed is not None
        return t, np.asarray(speed, dtype=np.float64)
    if stream.gyr is not None and _recorded(stream.gyr).any():
        return t, _gyro_yaw_rate(stream)
    return _orientation_yaw_rate(stream, max_rate_hz)


def _check_signal(stream: Stream, signal: Signal) -> None:
    """A :class:`ParameterError` for an unknown signal, a :class:`DataQualityError` naming the stream
    when it does not record what ``signal`` needs."""
    if signal not in SIGNALS:
        raise ParameterError(
            describe(
                "unknown shared signal",
                field="signal",
                expected=" / ".join(map(repr, SIGNALS)),
                found=repr(signal),
            )
        )
    problem = signal_problem(stream, signal)
    if problem is not None:
        raise DataQualityError(
            describe(
                f"cannot cross-correlate {signal!r}",
                file=stream.source or stream.name,
                field="clock.signal",
                expected=f"a stream that records what signal {signal!r} needs",
                found=problem,
                fix="choose another clock.signal ('yaw_rate', 'a_y', 'speed', 'acc') or give a known offset",
            )
        )


def _gyro_yaw_rate(stream: Stream) -> FloatArray:
    """Yaw rate from the gyro (rad/s, sensor axes): projected on the gravity direction (the unit mean
    specific force, pointing up) when all three accelerometer axes are recorded, else the gyro z axis.
    Unrecorded gyro axes do not contribute."""
    assert stream.gyr is not None
    g = np.where(_recorded(stream.gyr), stream.gyr, 0.0)
    if stream.acc is not None and _recorded(stream.acc).all():
        up = np.nanmean(stream.acc, axis=0)
        norm = float(np.linalg.norm(up))
        if np.isfinite(norm) and norm > 1.0:
            return np.asarray(g @ (up / norm))
    return np.asarray(g[:, 2])


def _orientation_yaw_rate(stream: Stream, max_rate_hz: float | None) -> tuple[FloatArray, FloatArray]:
    """Yaw rate from the orientation: the space-frame increment ``rotvec(R_{k+1} R_k⁻¹)/Δt`` over every
    k-th sample (rate at most ``max_rate_hz``), z component (sign flipped for a z-down reference), at
    the intervals' midpoints; NaN where either end is missing."""

    if stream.quat is None:
        raise stream.missing(
            "no rotation signal to cross-correlate",
            field="clock.signal",
            expected="orientation or angular velocity for signal 'yaw_rate'",
            fix="use signal = 'acc' or a known offset",
        )
    t = np.asarray(stream.t)
    step = 1
    if max_rate_hz is not None and t.size > 2:
        step = max(1, int(stream.measured_rate_hz // max_rate_hz))
    t = t[::step]
    q = stream.quat[::step]
    ok = finite_rows(q)
    pair = ok[:-1] & ok[1:]
    out = np.full(t.size - 1, np.nan)
    if pair.any():
        idx = np.flatnonzero(pair)
        # R_{k+1} R_k⁻¹ as Rotation computes it (msdata._quat), without building three Rotations
        unit = _quat.normalized(q[np.concatenate([idx, idx + 1])])
        increment = _quat.product(unit[idx.size :], _quat.inverse(unit[: idx.size]))
        rv = _quat.rotation_vectors(increment)
        out[idx] = _Z_UP.get(stream.reference_frame, 1.0) * rv[:, 2] / np.diff(t)[idx]
    return 0.5 * (t[:-1] + t[1:]), out
