"""Small array helpers shared by the stages (issue 23's hot loops).

:func:`finite_rows` is the one spelling of "rows with every component finite" for the (n, k) sample
arrays of the streams (vectors, quaternions): ``np.all(np.isfinite(a), axis=1)`` reduces over a
length-k axis, which NumPy does about ten times slower than k column-wise passes on long arrays.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def finite_rows(a: ArrayLike) -> NDArray[np.bool_]:
    """True where every component of the row is finite (not NaN, not ±inf): ``np.all(np.isfinite(a),
    axis=1)``, shape (n,) for an (n, k) array (all True for k = 0), and ``np.isfinite(a)`` itself for a
    1-D one.

    >>> finite_rows(np.array([[0.0, 1.0], [np.nan, 1.0], [2.0, np.inf]])).tolist()
    [True, False, False]
    """
    x = np.asarray(a)
    if x.ndim == 1:
        return np.isfinite(x)
    if x.ndim != 2 or x.shape[1] == 0:
        return np.asarray(np.all(np.isfinite(x), axis=1))
    out = np.isfinite(x[:, 0])
    for j in range(1, x.shape[1]):
        out &= np.isfinite(x[:, j])
    return out
