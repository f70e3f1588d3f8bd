"""Rotations with NaN rows, roll and yaw, earth reference frames and sensor axes (the conventions of
:mod:`msdata.frames`): ``target_from_source`` SciPy ``Rotation`` objects or (n, 4) scalar-last arrays,
vehicle and head x forward, y left, z up, earth ENU; standard gravity."""

from __future__ import annotations

import warnings
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from msdata import _quat
from msdata._arrays import finite_rows
from msdata.errors import ParameterError, describe

if TYPE_CHECKING:
    from scipy.spatial.transform import Rotation

GRAVITY_M_S2 = 9.80665
FloatArray = NDArray[np.float64]
_IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])


# ====================================================================== NaN-aware rotation helpers
def _rot() -> type[Rotation]:
    from scipy.spatial.transform import Rotation

    return Rotation


def _as_quat(r: Rotation | ArrayLike) -> FloatArray:
    R = _rot()
    if isinstance(r, R):
        q = np.asarray(r.as_quat(), dtype=np.float64)
        return q.reshape(-1, 4)
    return np.asarray(r, dtype=np.float64).reshape(-1, 4)


def _unit_rows(q: FloatArray) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Every row as a unit quaternion (invalid rows the identity), normalised as ``Rotation.from_quat``
    does (:mod:`msdata._quat`), and the validity mask: :func:`_from_valid` without the ``Rotation``."""
    ok = finite_rows(q)
    return _quat.normalized(np.where(ok[:, None], q, _IDENTITY)), ok


def _from_valid(q: FloatArray) -> tuple[Rotation, NDArray[np.bool_]]:
    """Rotation of all rows (invalid rows replaced by the identity) and the validity mask.

    A single row gives a single (broadcasting) rotation.
    """
    ok = finite_rows(q)
    qq = np.where(ok[:, None], q, _IDENTITY)
    if qq.shape[0] == 1:
        return _rot().from_quat(qq[0]), ok
    return _rot().from_quat(qq), ok


def compose(*rotations: Rotation | ArrayLike) -> FloatArray:
    """Product ``r1 · r2 · …`` (apply the last first) of rotations or (n, 4) xyzw arrays with NaN rows.

    Single rotations broadcast against arrays; a NaN row in any factor gives a NaN row.

    >>> from scipy.spatial.transform import Rotation as R
    >>> q = compose(R.from_euler("z", 90, degrees=True), np.array([[0, 0, 0, 1.0], [np.nan] * 4]))
    >>> np.round(q[0], 6).tolist(), bool(np.isnan(q[1]).all())
    ([0.0, 0.0, 0.707107, 0.707107], True)
    """
    qs = [_as_quat(r) for r in rotations]
    n = max(q.shape[0] for q in qs)
    # merge neighbouring single rotations and drop identities first: every product with a stack
    # costs a pass over all samples
    merged: list[FloatArray] = []
    for q in qs:
        if q.shape[0] == 1 and merged and merged[-1].shape[0] == 1:
            merged[-1] = _quat.product(_quat.normalized(merged[-1]), _quat.normalized(q))
        else:
            merged.append(q)
    ident = [
        q.shape[0] == 1 and bool(np.all(np.isfinite(q))) and abs(abs(q[0, 3]) - 1.0) < 1e-15 for q in merged
    ]
    kept = [q for q, i in zip(merged, ident, strict=True) if not i] or [merged[0]]
    ok = np.ones(n, dtype=bool)
    out: FloatArray | None = None
    for q in kept:  # NumPy products, Rotation's arithmetic (msdata._quat)
        r, v = _unit_rows(q)
        ok &= v if v.size == n else bool(v.all())
        out = r if out is None else _quat.product(out, r)
    assert out is not None
    res = np.array(out, dtype=np.float64).reshape(-1, 4)
    if res.shape[0] != n:
        res = np.broadcast_to(res, (n, 4)).copy()
    res[~ok] = np.nan
    return res


def rotate(rotation: Rotation | ArrayLike, vectors: ArrayLike) -> FloatArray:
    """Apply rotations (Rotation or (n, 4) xyzw array, NaN rows allowed) to vectors, shape (n, 3).

    One rotation broadcasts over many vectors and one vector over many rotations; a NaN rotation or
    vector gives a NaN row, except that one rotation applied to a vector with some NaN (unrecorded)
    components leaves NaN only in the components those feed (:func:`_rotate_partial`).
    """
    v = np.asarray(vectors, dtype=np.float64).reshape(-1, 3)
    q = _as_quat(rotation)
    r, ok = _from_valid(q)
    vok = finite_rows(v)
    out = np.asarray(r.apply(np.where(vok[:, None], v, 0.0)), dtype=np.float64).reshape(-1, 3)
    n = out.shape[0]
    bad = ~(np.broadcast_to(ok, (n,)) if ok.size in (1, n) else ok) | ~np.broadcast_to(vok, (n,))
    out[bad] = np.nan
    partial = ~vok & np.any(np.isfinite(v), axis=1)
    if q.shape[0] == 1 and ok.all() and partial.any():
        out[partial] = _rotate_partial(r.as_matrix().reshape(3, 3), v[partial])
    return out


def _rotate_partial(m: FloatArray, v: FloatArray) -> FloatArray:
    """``m @ v`` for vectors with unrecorded (NaN) components: an output component is NaN only when a
    NaN input component contributes to it (so a rotation that keeps the z axis keeps x and y of a
    vector without z)."""
    nan = ~np.isfinite(v)
    out = np.where(nan, 0.0, v) @ m.T
    out[(nan.astype(np.float64) @ (np.abs(m.T) > 1e-12).astype(np.float64)) > 0] = np.nan
    return np.asarray(out, dtype=np.float64)


def invert(q: Rotation | ArrayLike) -> FloatArray:
    """Inverse rotations as an (n, 4) xyzw array (NaN rows kept)."""
    q = _as_quat(q)
    r, ok = _unit_rows(q)
    out = _quat.inverse(r)
    out[~ok] = np.nan
    return out


def _euler_zyx(q: FloatArray) -> FloatArray:
    r, ok = _from_valid(q)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # gimbal lock at ±90° pitch
        e = np.asarray(r.as_euler("ZYX"), dtype=np.float64).reshape(-1, 3)
    e[~ok] = np.nan
    return e


def roll_angle(earth_from_body: Rotation | ArrayLike) -> FloatArray:
    """Roll φ of a body w.r.t. the earth vertical, rad: the X angle of the intrinsic Z-Y-X decomposition.

    φ > 0 is a right-hand rotation about the body's +x (forward) axis: right side down, left side up.
    It is the rotation about the body's own x axis that takes its y axis out of the horizontal plane
    (``atan2(y_b·up, z_b·up)``), so it depends neither on the heading nor on the pitch. NaN rows give
    NaN.

    >>> from scipy.spatial.transform import Rotation as R
    >>> r = R.from_euler("ZYX", [[40, 15, 10]], degrees=True)   # yaw 40°, pitch 15°, roll 10°
    >>> round(float(np.degrees(roll_angle(r))[0]), 9)
    10.0
    """
    return _euler_zyx(_as_quat(earth_from_body))[:, 2]


def yaw_angle(earth_from_body: Rotation | ArrayLike) -> FloatArray:
    """Yaw (heading) ψ, rad, counter-clockwise from the reference x axis seen from above (Z of Z-Y-X)."""
    return _euler_zyx(_as_quat(earth_from_body))[:, 0]


# ====================================================================== reference frames and axes
def enu_from_reference(frame: str) -> Rotation:
    """Rotation ``enu_from_<frame>`` for an earth frame ``"ENU"``, ``"NWU"``, ``"NED"`` or ``"ZUP"``.

    NED (north, east, down): x_E = y_N... i.e. E = NED y, N = NED x, U = −NED z.
    NWU (north, west, up): E = −W, N = N, U = U (90° about z).
    ZUP (z up, heading arbitrary): identity, i.e. taken as ENU with an unknown constant heading; the
    vertical (roll, pitch, gravity) is exact, headings are only meaningful relative to each other.

    >>> np.round(enu_from_reference("NED").apply([1.0, 0.0, 0.0]), 12).tolist()   # north
    [0.0, 1.0, 0.0]
    """
    R = _rot()
    mats = {
        "ENU": np.eye(3),
        "ZUP": np.eye(3),
        "NED": np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]),
        "NWU": np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]),
    }
    if frame not in mats:
        raise ParameterError(
            describe(
                "unknown earth reference frame",
                field="reference_frame",
                expected="'ENU', 'NWU', 'NED' or 'ZUP' (z up, heading arbitrary)",
                found=repr(frame),
                fix="set reference_frame in the sensor's manifest entry",
            )
        )
    return R.from_matrix(mats[frame])


def flu_from_axes(axes: str) -> Rotation:
    """Rotation from a sensor-axes convention to x forward / y left / z up.

    ``"FLU"`` (or ``"unknown"``, taken as FLU) → identity; ``"FRD"`` (x fwd, y right, z down) → 180°
    about x.
    """
    R = _rot()
    if axes in ("FLU", "unknown"):
        return R.identity()
    if axes == "FRD":
        return R.from_matrix(np.diag([1.0, -1.0, -1.0]))
    raise ParameterError(
        describe("unknown sensor axes", field="sensor_axes", expected="'FLU' or 'FRD'", found=repr(axes))
    )


def earth_from_body(
    reference_from_sensor: Rotation | ArrayLike,
    *,
    reference_frame: str,
    body_from_sensor: Rotation | None = None,
    sensor_axes: str = "FLU",
) -> FloatArray:
    """``enu_from_body`` from a sensor's ``reference_from_sensor`` orientation, (n, 4) xyzw (NaN rows kept).

    ``earth_from_body = enu_from_reference · reference_from_sensor · flu_from_axes⁻¹ · body_from_sensor⁻¹``.

    Parameters
    ----------
    reference_from_sensor
        Sensor orientation in its reference frame.
    reference_frame
        ``"ENU"``, ``"NWU"`` or ``"NED"``.
    body_from_sensor
        Mounting (head_from_sensor / vehicle_from_sensor) in FLU sensor axes; identity when ``None``.
    sensor_axes
        ``"FLU"`` or ``"FRD"``: the axes the stored orientation refers to.
    """
    R = _rot()
    m = body_from_sensor if body_from_sensor is not None else R.identity()
    return compose(
        enu_from_reference(reference_frame),
        reference_from_sensor,
        flu_from_axes(sensor_axes).inv(),
        m.inv(),
    )


def body_vectors(
    vectors: ArrayLike | None, *, body_from_sensor: Rotation | None = None, sensor_axes: str = "FLU"
) -> FloatArray | None:
    """Sensor-axes vectors (acc, gyr) in body axes: ``body_from_sensor · flu_from_axes · v``."""
    if vectors is None:
        return None
    R = _rot()
    m = body_from_sensor if body_from_sensor is not None else R.identity()
    return rotate(m * flu_from_axes(sensor_axes), vectors)
