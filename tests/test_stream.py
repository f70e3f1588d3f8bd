"""The Stream type and its validating constructor."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from msdata import FormatError, ParameterError, Stream, build_stream


def _acc(n: int) -> np.ndarray:
    return np.tile([0.0, 0.0, 9.81], (n, 1))


def test_build_from_ns_keeps_precision_and_epoch() -> None:
    t_ns = 1_700_000_000_000_000_000 + np.arange(5, dtype=np.int64) * 10_000_000
    s = build_stream(name="imu", t_ns=t_ns, acc=_acc(5), clock="header.stamp")
    assert s.epoch_ns == int(t_ns[0])
    np.testing.assert_allclose(s.t, [0.0, 0.01, 0.02, 0.03, 0.04], rtol=0, atol=1e-15)
    assert s.start_ns == int(t_ns[0])
    assert s.measured_rate_hz == pytest.approx(100.0)
    assert s.quantities == ("acc",)
    assert s.findings == ()
    df = s.to_frame()
    assert list(df.columns) == ["t_s", "time_ns", "acc_x_m_s2", "acc_y_m_s2", "acc_z_m_s2"]
    assert df["time_ns"].tolist() == t_ns.tolist()


def test_quaternion_order_is_explicit() -> None:
    r = Rotation.from_euler("x", [[10], [20], [30]], degrees=True)
    wxyz = r.as_quat()[:, [3, 0, 1, 2]]
    s = build_stream(name="o", t_s=[0.0, 0.1, 0.2], quat=wxyz, quat_order="wxyz")
    np.testing.assert_allclose(s.rotation().as_euler("xyz", degrees=True)[:, 0], [10, 20, 30])
    np.testing.assert_allclose(s.quat_in("wxyz"), wxyz)
    df = s.to_frame()
    np.testing.assert_allclose(df[["quat_w", "quat_x", "quat_y", "quat_z"]].to_numpy(), wxyz)


def test_all_zero_quaternion_means_not_provided() -> None:
    s = build_stream(name="o", t_s=[0.0, 0.1], acc=_acc(2), quat=np.zeros((2, 4)))
    assert s.quat is None
    assert s.quantities == ("acc",)


def test_duplicate_times_are_reported_and_first_kept() -> None:
    acc = _acc(4)
    acc[2, 0] = 5.0
    s = build_stream(name="a", t_s=[0.0, 0.1, 0.1, 0.2], acc=acc)
    assert s.n_samples == 3
    assert s.acc is not None and s.acc[1, 0] == 0.0
    (f,) = [f for f in s.findings if f.code == "duplicate_times"]
    assert f.count == 1


def test_backward_times_raise_with_position() -> None:
    with pytest.raises(FormatError, match=r"times go backwards.*sample 2"):
        build_stream(name="a", t_s=[0.0, 0.2, 0.1], acc=_acc(3), source="x.csv")
    s = build_stream(name="a", t_s=[0.0, 0.2, 0.1], acc=_acc(3), allow_unsorted=True)
    np.testing.assert_array_equal(s.t, [0.0, 0.1, 0.2])
    assert any(f.code == "unsorted_times" for f in s.findings)


def test_nan_rows_dropped_partial_nan_counted() -> None:
    acc = _acc(5)
    acc[1] = np.nan
    acc[3, 2] = np.nan
    s = build_stream(name="a", t_s=np.arange(5) * 0.01, acc=acc)
    assert s.n_samples == 4
    codes = {f.code: f.count for f in s.findings}
    assert codes["nan_rows"] == 1
    assert codes["nan_values"] == 1


def test_gap_is_a_finding() -> None:
    t = np.r_[np.arange(100) * 0.01, 2.0 + np.arange(100) * 0.01]
    s = build_stream(name="a", t_s=t, acc=_acc(200), nominal_rate_hz=100.0)
    (gap,) = [f for f in s.findings if f.code == "gap"]
    assert gap.count == 1
    assert "about 100 samples missing" in gap.message


def test_rate_mismatch_is_a_finding() -> None:
    s = build_stream(name="a", t_s=np.arange(50) * 0.02, acc=_acc(50), nominal_rate_hz=100.0)
    assert any(f.code == "rate_mismatch" for f in s.findings)
    # half the stated rate is not the log's (more than RATE_TRUST off): the stream's rate is the measured
    assert s.rate_hz == pytest.approx(50.0) and s.nominal_rate_hz == 100.0
    assert s.measured_rate_hz == pytest.approx(50.0)
    near = build_stream(name="a", t_s=np.arange(50) * 0.0101, acc=_acc(50), nominal_rate_hz=100.0)
    assert near.rate_hz == 100.0 and near.measured_rate_hz == pytest.approx(1 / 0.0101)  # 1 % off: stated


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"t_s": [], "acc": np.zeros((0, 3))}, "no samples"),
        ({"t_s": [0.0, 1.0], "acc": np.zeros((3, 3))}, r"acc has the wrong shape"),
        ({"t_s": [0.0, 1.0]}, "no motion quantity"),
        ({"t_s": [0.0, 1.0], "acc": [["a", "b", "c"], ["d", "e", "f"]]}, "not numbers"),
        ({"t_s": [0.0, 1.0], "acc": np.full((2, 3), np.nan)}, "no usable samples"),
    ],
    ids=["empty", "shape", "nothing", "text", "all-nan"],
)
def test_bad_input_is_a_clear_error(kwargs: dict, match: str) -> None:
    with pytest.raises(FormatError, match=match):
        build_stream(name="bad", source="bad.csv", **kwargs)


def test_constructor_rejects_non_increasing_and_is_read_only() -> None:
    with pytest.raises(FormatError, match="strictly increasing"):
        Stream(name="s", t=np.array([0.0, 0.0]), acc=_acc(2))
    s = Stream(name="s", t=np.array([0.0, 1.0]), acc=_acc(2))
    assert s.acc is not None
    with pytest.raises(ValueError, match="read-only"):
        s.acc[0, 0] = 1.0
    with pytest.raises(ParameterError, match="reference frame"):
        Stream(name="s", t=np.array([0.0, 1.0]), acc=_acc(2), reference_frame="XYZ")


def test_take_between_and_log() -> None:
    s = build_stream(name="a", t_s=np.arange(10) * 0.1, acc=_acc(10), extras={"speed": np.arange(10)})
    w = s.between(0.2, 0.5).with_log("cut 0.2-0.5 s")
    np.testing.assert_allclose(w.t, [0.2, 0.3, 0.4, 0.5])
    np.testing.assert_allclose(w.extras["speed"], [2, 3, 4, 5])
    assert w.log[-1] == "cut 0.2-0.5 s"
    summary = w.summary()
    assert summary["n_samples"] == 4 and summary["quantities"] == ["acc"]


def test_an_axis_nan_throughout_is_not_recorded_not_missing() -> None:
    acc = _acc(10)
    acc[:, 2] = np.nan
    acc[4, 0] = np.nan
    s = build_stream(name="a", t_s=np.arange(10) * 0.1, acc=acc)
    codes = {f.code: f for f in s.findings}
    assert "axis z" in codes["axis_not_recorded"].message
    assert codes["nan_values"].count == 1  # only the real gap in x, not the unrecorded z axis


def test_losing_samples_to_duplicate_times_is_critical_repeating_them_is_not() -> None:
    """More than 5 % of the samples lost to repeated times (other values at the same time) is critical;
    a logger that repeats a slower sensor's last sample on every row loses nothing."""
    t = np.repeat(np.arange(20.0), 5)  # a 1-s clock at 5 Hz: 80 % of the samples share a time
    acc = np.column_stack([np.arange(100.0), np.zeros(100), np.full(100, 9.81)])
    (f,) = [f for f in build_stream(name="a", t_s=t, acc=acc).findings if f.code == "duplicate_times"]
    assert f.severity == "critical" and f.count == 80 and "80 with other values are lost" in f.message
    same = np.repeat(acc[::5], 5, axis=0)  # the same sample written five times
    (g,) = [f for f in build_stream(name="a", t_s=t, acc=same).findings if f.code == "duplicate_times"]
    assert g.severity == "warning" and g.count == 80 and "no data lost" in g.message
    few = build_stream(name="a", t_s=np.r_[np.arange(99.0), 98.0], acc=acc)
    assert [x.severity for x in few.findings if x.code == "duplicate_times"] == ["warning"]  # 1 of 100


def test_a_missing_quantity_error_names_the_file_and_what_the_stream_has() -> None:
    """:meth:`Stream.missing` is the one owner of the "stream has no X" errors (frames, align, stream)."""
    from msdata.errors import DataQualityError
    from msdata.frames import compute_vehicle_frames

    s = build_stream(name="imu", t_s=[0.0, 0.1, 0.2], gyr=np.zeros((3, 3)))
    err = s.missing("no acc here", field="acc", expected="specific force (m/s²)", fix="record it")
    assert isinstance(err, DataQualityError)
    assert str(err) == (
        "imu: no acc here (field 'acc'): expected specific force (m/s²), found quantities gyr. "
        "Fix: record it."
    )
    assert isinstance(s.missing("x", field="f", expected="e", error=ParameterError), ParameterError)
    with pytest.raises(
        DataQualityError, match=r"^imu: the vehicle IMU has no acceleration .*quantities gyr\.$"
    ):
        compute_vehicle_frames(s)
    with pytest.raises(FormatError, match=r"^imu: stream has no orientation .*found none\.$"):
        s.rotation()
    with pytest.raises(FormatError, match=r"^imu: stream has no orientation .*found none\.$"):
        s.quat_in()
