"""Quaternion products in NumPy, for the hot loops of the frames (issue 23): scalar-last ``(x, y, z, w)``
arrays of shape (n, 4), or (1, 4) to broadcast.

The same arithmetic as SciPy's ``Rotation`` in the same order (its ``from_quat`` normalisation and its
``__mul__``: the product of the normalised factors, normalised again), without building ``Rotation``
objects: on 60 000 samples a ``Rotation`` product took about 55 ms with SciPy 1.17, these take a few
ms. The results are the ones ``Rotation`` gives: identical to the bit on SciPy 1.15 and 1.17 (measured
on 10⁶ random quaternions), and ``tests/test_quat.py`` compares them with SciPy's within 4 ULP of 1.0
(another release could round differently). Used by the frames' ``compose``, ``invert`` and angular
velocity, and by the resampling's SLERP; where ``Rotation`` is the clear API (Euler angles, rotation
vectors) the code keeps it: :func:`rotation_vectors` is ``Rotation.as_rotvec`` on quaternions these
functions made unit already.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def normalized(q: FloatArray) -> FloatArray:
    """``q`` divided by its norm, row by row, as ``Rotation.from_quat`` does (zero rows refused)."""
    x, y, z, w = _columns(q)
    norm = np.sqrt(x * x + y * y + z * z + w * w)
    if np.any(norm == 0.0):
        raise ValueError("Found zero norm quaternions in `quat`.")
    return q / norm[:, None]


def product(p: FloatArray, q: FloatArray) -> FloatArray:
    """``p · q`` (apply ``q`` first) of unit quaternions, normalised: ``Rotation`` ``p * q``'s quaternion.

    >>> import numpy as np
    >>> z90 = np.array([[0.0, 0.0, np.sqrt(0.5), np.sqrt(0.5)]])
    >>> np.round(product(z90, z90), 12).tolist()
    [[0.0, 0.0, 1.0, 0.0]]
    """
    return normalized(_hamilton(p, q))


def _hamilton(p: FloatArray, q: FloatArray) -> FloatArray:
    """The Hamilton product ``p · q`` row by row, unnormalised, in SciPy's order of operations."""
    px, py, pz, pw = _columns(p)
    qx, qy, qz, qw = _columns(q)
    out = np.empty((4, max(p.shape[0], q.shape[0])))
    out[0] = pw * qx + qw * px + (py * qz - pz * qy)
    out[1] = pw * qy + qw * py + (pz * qx - px * qz)
    out[2] = pw * qz + qw * pz + (px * qy - py * qx)
    out[3] = pw * qw - px * qx - py * qy - pz * qz
    return np.ascontiguousarray(out.T)


def _columns(q: FloatArray) -> FloatArray:
    """The four components of ``q`` as four contiguous rows (the arithmetic on them is the same, element
    by element, as on ``q``'s strided columns, and about twice as fast on long arrays)."""
    return np.ascontiguousarray(q.T)


def inverse(q: FloatArray) -> FloatArray:
    """The inverse of unit quaternions (the vector part negated, as ``Rotation.inv``), a new array."""
    return q * _CONJUGATE


_CONJUGATE = np.array([-1.0, -1.0, -1.0, 1.0])


def rotation_vectors(unit: FloatArray) -> FloatArray:
    """The rotation vectors (n, 3), rad, of unit quaternions (n, 4), not normalised again: SciPy's
    ``Rotation.as_rotvec`` (the clear API for them), without ``from_quat``'s second normalisation.

    >>> np.round(rotation_vectors(np.array([[0.0, 0.0, np.sqrt(0.5), np.sqrt(0.5)]])), 12).tolist()
    [[0.0, 0.0, 1.570796326795]]
    """
    from scipy.spatial.transform import Rotation

    return np.asarray(Rotation(unit, normalize=False, copy=False).as_rotvec(), dtype=np.float64)


def from_euler_deg(seq: str, angles_deg: Sequence[float]) -> FloatArray:
    """The quaternion (4,) of Euler angles in degrees, ``seq`` 1–3 axes, all of ``xyz`` (extrinsic) or
    all of ``XYZ`` (intrinsic), no axis twice in a row: ``Rotation.from_euler(seq, angles,
    degrees=True)``'s arithmetic (the elementary rotations' products, unnormalised, with the C library's
    sine and cosine; identical to the bit on SciPy 1.15 and 1.17 over 12 600 random cases). The session
    reads mountings with it, so that reading a manifest does not import ``scipy.spatial`` (0.7 s).

    >>> np.round(from_euler_deg("z", [90.0]), 12).tolist()
    [0.0, 0.0, 0.707106781187, 0.707106781187]
    """
    if len(seq) != len(angles_deg):
        raise ValueError(f"sequence {seq!r} needs {len(seq)} angles, found {len(angles_deg)}")
    if any(a == b for a, b in itertools.pairwise(seq)):
        raise ValueError(f"Expected consecutive axes to be different, got {seq}")  # SciPy's words
    intrinsic = seq.isupper()
    q: FloatArray | None = None
    for axis, deg in zip(seq.lower(), angles_deg, strict=True):
        rad = float(deg) * (np.pi / 180.0)
        e = np.array([[0.0, 0.0, 0.0, math.cos(rad / 2)]])
        e[0, "xyz".index(axis)] = math.sin(rad / 2)
        q = e if q is None else (_hamilton(q, e) if intrinsic else _hamilton(e, q))
    assert q is not None
    return q[0]
