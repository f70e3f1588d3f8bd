"""msdata._quat against SciPy's Rotation (the reference it replaces in the frames' hot loops).

The comparisons allow 4 ULP (of 1.0, for unit quaternions): the arithmetic is Rotation's in the same
order, and on the SciPy releases this project was measured with (the newest and the lowest its
pyproject allows) it was identical to the bit; another release could order a sum differently, which
must not fail a user's test run."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation as R  # noqa: N817

from msdata import _quat
from msdata.frames import angular_velocity_from_orientation, compose, invert

N = 20_000


def _unit(seed: int) -> np.ndarray:
    return np.asarray(R.random(N, random_state=seed).as_quat())


def test_normalized_is_from_quat() -> None:
    q = np.random.default_rng(0).normal(size=(N, 4)) * 3.0
    np.testing.assert_array_max_ulp(_quat.normalized(q), R.from_quat(q).as_quat(), maxulp=4)


def test_product_and_inverse_are_rotations() -> None:
    # the factors normalised first, as Rotation.from_quat does (a unit quaternion's norm is 1 only to
    # rounding: normalising it again can move its last bit)
    p, q = _quat.normalized(_unit(1)), _quat.normalized(_unit(2))
    one = 2.3e-16  # one ULP of 1.0: the components of unit quaternions
    ref = (R.from_quat(p) * R.from_quat(q)).as_quat()
    np.testing.assert_allclose(_quat.product(p, q), ref, rtol=0, atol=4 * one)
    ref = (R.from_quat(p[0]) * R.from_quat(q)).as_quat()
    np.testing.assert_allclose(_quat.product(p[:1], q), ref, rtol=0, atol=4 * one)
    np.testing.assert_allclose(
        _quat.inverse(_quat.normalized(p)), R.from_quat(p).inv().as_quat(), rtol=0, atol=one
    )
    # p · p⁻¹ is the identity (up to the quaternion's sign)
    ident = _quat.product(p, _quat.inverse(p))
    np.testing.assert_allclose(np.abs(ident[:, 3]), 1.0, atol=1e-15)


def test_a_zero_quaternion_is_refused() -> None:
    with pytest.raises(ValueError, match="zero norm"):
        _quat.normalized(np.array([[0.0, 0.0, 0.0, 0.0]]))


def test_the_frames_helpers_agree_with_rotation() -> None:
    """compose, invert and the angular velocity, now on NumPy products, against Rotation directly."""
    p, q = _unit(3), _unit(4)
    p[::101] = np.nan
    z = R.from_euler("z", 30, degrees=True)
    ok = np.isfinite(p[:, 0])
    got = compose(z, p, q)
    ref = (z * R.from_quat(p[ok]) * R.from_quat(q[ok])).as_quat()
    np.testing.assert_allclose(got[ok], ref, rtol=0, atol=1e-15)
    assert np.isnan(got[~ok]).all()
    inv = invert(p)
    np.testing.assert_allclose(inv[ok], R.from_quat(p[ok]).inv().as_quat(), rtol=0, atol=1e-15)
    assert np.isnan(inv[~ok]).all()
    t = np.arange(N) * 0.01
    w_true = np.array([0.1, -0.2, 0.5])
    rot = R.from_rotvec(np.outer(t, w_true))
    w = angular_velocity_from_orientation(t, rot)
    np.testing.assert_allclose(w, np.broadcast_to(w_true, w.shape), atol=1e-9)


def test_the_resampling_slerp_is_scipys() -> None:
    """The resampling's SLERP (NumPy products) against SciPy's Slerp, with sign flips between samples
    (q and −q are one rotation), query times on the first and the last sample and between samples."""
    from scipy.spatial.transform import Slerp

    from msdata.align._resample import _slerp

    rng = np.random.default_rng(5)
    ts = np.cumsum(rng.uniform(0.005, 0.015, N))
    qs = np.asarray(R.from_rotvec(np.cumsum(rng.normal(scale=0.02, size=(N, 3)), axis=0)).as_quat())
    qs[::7] *= -1.0
    gs = np.sort(rng.uniform(ts[0], ts[-1], N))
    gs[:2], gs[-1] = ts[0], ts[-1]
    ref = Slerp(ts, R.from_quat(qs))(gs).as_quat()
    np.testing.assert_allclose(_slerp(ts, qs, gs), ref, rtol=0, atol=4 * 2.3e-16)


@pytest.mark.parametrize("every", [1, 3, 40])
def test_the_slerp_to_a_grid_uses_the_bracketing_samples(every: int) -> None:
    """``_slerp_at`` (only the samples around the query times enter the SLERP) against SciPy's Slerp over
    all the samples: a grid as dense as the samples (``every`` 1), sparser (3, 40: skipped samples), and
    times on samples, which take the sample itself."""
    from scipy.spatial.transform import Slerp

    from msdata.align._resample import _slerp_at

    rng = np.random.default_rng(11 + every)
    ts = np.cumsum(rng.uniform(0.005, 0.015, N))
    qs = np.asarray(R.from_rotvec(np.cumsum(rng.normal(scale=0.02, size=(N, 3)), axis=0)).as_quat())
    gs = np.sort(rng.uniform(ts[0], ts[-1], N // every))
    on = rng.choice(N, size=N // (10 * every), replace=False)
    gs = np.unique(np.concatenate([gs, ts[on]]))
    got = _slerp_at(ts, qs, gs)
    ref = Slerp(ts, R.from_quat(qs))(gs).as_quat()
    same = np.sign(got[:, 3:]) * np.sign(ref[:, 3:])  # q and -q are one rotation
    np.testing.assert_allclose(got * same, ref, rtol=0, atol=4 * 2.3e-16)
    hit = np.isin(gs, ts)
    assert hit.sum() >= N // (10 * every) and (got[hit] == qs[np.searchsorted(ts, gs[hit])]).all()


@pytest.mark.parametrize("seq", ["x", "Z", "xy", "YX", "zyx", "ZYX", "xyx", "ZXZ", "yzx"])
def test_euler_angles_are_scipys(seq: str) -> None:
    rng = np.random.default_rng(len(seq) * 7 + ord(seq[0]))
    for _ in range(200):
        deg = rng.uniform(-720.0, 720.0, len(seq))
        ref = np.ravel(R.from_euler(seq, deg, degrees=True).as_quat())
        np.testing.assert_allclose(_quat.from_euler_deg(seq, deg.tolist()), ref, rtol=0, atol=4 * 2.3e-16)


def test_euler_angles_refuse_what_scipy_refuses() -> None:
    with pytest.raises(ValueError, match="consecutive axes") as ours:
        _quat.from_euler_deg("xxy", [1.0, 2.0, 3.0])
    with pytest.raises(ValueError) as scipys:
        R.from_euler("xxy", [1.0, 2.0, 3.0], degrees=True)
    assert str(ours.value) == str(scipys.value)
    with pytest.raises(ValueError, match="needs 2 angles"):
        _quat.from_euler_deg("xy", [1.0])
