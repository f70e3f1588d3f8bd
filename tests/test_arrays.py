"""msdata._arrays.finite_rows against NumPy's own spelling of the same mask."""

from __future__ import annotations

import numpy as np
import pytest

from msdata._arrays import finite_rows


def _spoiled(shape: tuple[int, ...], seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    a = rng.normal(size=shape)
    flat = a.reshape(-1)
    if flat.size:
        pick = rng.integers(0, flat.size, max(1, flat.size // 20))
        flat[pick[0::3]] = np.nan
        flat[pick[1::3]] = np.inf
        flat[pick[2::3]] = -np.inf
    return a


@pytest.mark.parametrize("shape", [(0, 4), (7, 0), (1000, 1), (1000, 3), (1000, 4), (50, 9)])
def test_finite_rows_is_numpy_row_mask(shape: tuple[int, int]) -> None:
    a = _spoiled(shape, 3)
    want = np.all(np.isfinite(a), axis=1)
    got = finite_rows(a)
    assert got.dtype == np.bool_ and got.shape == want.shape
    assert np.array_equal(got, want)
    if a.size:
        assert not got.all()  # the spoiled rows are found
    # strided and Fortran-ordered views give the same mask
    assert np.array_equal(finite_rows(np.asfortranarray(a)), want)
    assert np.array_equal(finite_rows(a[::2]), want[::2])


def test_finite_rows_one_and_three_dimensions() -> None:
    v = _spoiled((200,), 4)
    assert np.array_equal(finite_rows(v), np.isfinite(v))
    c = _spoiled((20, 5, 3), 5)
    assert np.array_equal(finite_rows(c), np.all(np.isfinite(c), axis=1))


def test_finite_rows_leaves_its_input_alone() -> None:
    a = _spoiled((100, 4), 6)
    before = a.copy()
    finite_rows(a)
    assert np.array_equal(a, before, equal_nan=True)
