"""Silent wrong numbers the fault battery found (issue 26, item 5, in part): impossible magnitudes for a
car ride and a frozen sensor are masked with findings (msdata.pipeline.load.plausibility)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from msdata import build_stream
from msdata.pipeline.load import FROZEN_KINDS, FROZEN_S, PLAUSIBLE_LIMITS, plausibility

FS = 100.0


def _imu(seed: int = 0, n: int = 3000) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    t = np.arange(n) / FS
    acc = np.column_stack([np.zeros(n), np.zeros(n), np.full(n, 9.81)]) + rng.normal(0, 0.02, (n, 3))
    gyr = rng.normal(0, 0.005, (n, 3))
    quat = Rotation.from_rotvec(rng.normal(0, 0.01, (n, 3))).as_quat()
    return t, acc, gyr, quat


def test_an_acceleration_spike_of_92_g_is_masked_in_a_vehicle_imu() -> None:
    t, acc, gyr, quat = _imu()
    acc[1000:1010, 2] = 900.0  # 92 g for 10 rows: below the sensor limit (100 g), impossible in a car
    s, found = plausibility(build_stream(name="v", t_s=t, acc=acc, gyr=gyr, quat=quat), "vehicle_imu")
    assert [f.code for f in found] == ["implausible_values"] and found[0].count == 10
    assert "80 m/s²" in found[0].message and "10.000 s" in found[0].message
    assert s.acc is not None and np.isnan(s.acc[1000:1010]).all() and np.isfinite(s.acc[:1000]).all()
    assert np.isfinite(s.gyr).all()  # the other quantities are untouched


def test_limits_follow_the_kind() -> None:
    t, acc, gyr, quat = _imu()
    gyr[500:505, 0] = 10.0  # 10 rad/s: a fast head turn, not a car
    for kind, n_bad in (("vehicle_imu", 5), ("head_orientation", 0)):
        _, found = plausibility(build_stream(name="x", t_s=t, acc=acc, gyr=gyr, quat=quat), kind)
        assert sum(f.count or 0 for f in found if f.code == "implausible_values") == n_bad, kind
    assert PLAUSIBLE_LIMITS["vehicle_imu"][1] < 10.0 < PLAUSIBLE_LIMITS["head_orientation"][1]


@pytest.mark.parametrize(("seconds", "frozen"), [(150.0, True), (12.0, True), (5.0, False)])
def test_a_frozen_head_sensor_is_masked(seconds: float, frozen: bool) -> None:
    t, _, _, quat = _imu(n=20000)
    k = round(seconds * FS)
    quat[5000 : 5000 + k] = quat[5000]  # the logger repeats its last sample
    s, found = plausibility(build_stream(name="h", t_s=t, quat=quat), "head_orientation")
    codes = [f.code for f in found]
    if not frozen:
        assert codes == [] and s.quat is not None and np.isfinite(s.quat).all()
        return
    assert codes == ["sensor_frozen"] and found[0].count == k
    assert f"{(k - 1) / FS:.1f} s" in found[0].message and f"≥ {FROZEN_S:g} s" in found[0].message
    assert s.quat is not None and np.isnan(s.quat[5000 : 5000 + k]).all()
    assert np.isfinite(s.quat[:5000]).all() and np.isfinite(s.quat[5000 + k :]).all()


def test_a_parked_car_repeating_its_values_is_not_frozen() -> None:
    """A CAN-derived or filtered vehicle signal legitimately repeats exactly through a 60-s stop."""
    t, acc, gyr, _ = _imu(n=20000)
    acc[5000:11000] = acc[5000]
    gyr[5000:11000] = gyr[5000]
    s, found = plausibility(build_stream(name="car", t_s=t, acc=acc, gyr=gyr), "vehicle_imu")
    assert found == [] and s.acc is not None and np.isfinite(s.acc).all()
    assert "vehicle_imu" not in FROZEN_KINDS and "head_orientation" in FROZEN_KINDS


def test_one_head_file_for_both_roles_is_a_manifest_error(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """The sample's P01-mild with the passenger's head file named for the driver too."""
    import re

    from sessions import make_session

    from msdata.errors import ManifestError
    from msdata.session import load_session

    root = make_session(tmp_path / "s", ["P01-mild"])
    text = (root / "session.toml").read_text(encoding="utf-8")
    text = re.sub(r"raw/P01-mild/ic3_driver\.csv", "raw/P01-mild/ic3_passenger.csv", text)
    (root / "session.toml").write_text(text, encoding="utf-8")
    with pytest.raises(ManifestError) as err:
        load_session(root)
    assert any(
        "head_orientation.driver and head_orientation.passenger are the same recording (ic3_passenger.csv)"
        in p
        for p in err.value.problems
    )


@pytest.mark.parametrize("fmt", ["xsens", "columns"])
def test_a_file_cut_in_the_middle_of_a_row_says_so(tmp_path, fmt: str) -> None:  # type: ignore[no-untyped-def]
    """The last row of a cut file (fewer cells than the header, no line end) is left out with a
    ``truncated_row`` warning; a complete file (with or without a final line end) gives none."""
    import shutil

    import msdata
    from msdata.runner import sample_session_path

    raw = sample_session_path() / "raw" / "P01-mild"
    name = "mtig.txt" if fmt == "xsens" else "waa_driver.csv"
    src = raw / name
    whole = tmp_path / "whole" / name
    whole.parent.mkdir()
    shutil.copy(src, whole)
    if fmt == "columns":
        shutil.copy(raw / f"{name}.columns.toml", whole.parent / f"{name}.columns.toml")
    full = msdata.load_stream(whole)
    assert "truncated_row" not in {f.code for f in full.findings}
    text = src.read_text(encoding="utf-8")
    last = text.rstrip("\n").rsplit("\n", 1)[-1]
    cut_at = len(text.rstrip("\n")) - len(last) + len(last) // 2  # half of the last line's cells
    cut = tmp_path / "cut" / name
    cut.parent.mkdir()
    if fmt == "columns":
        shutil.copy(raw / f"{name}.columns.toml", cut.parent / f"{name}.columns.toml")
    cut.write_text(text[:cut_at], encoding="utf-8")
    s = msdata.load_stream(cut)
    found = [f for f in s.findings if f.code == "truncated_row"]
    assert len(found) == 1 and found[0].severity == "warning" and "no line end" in found[0].message
    assert s.n_samples == full.n_samples - 1
    np.testing.assert_array_equal(s.t, full.t[:-1])
    no_end = tmp_path / "noend" / name
    no_end.parent.mkdir()
    if fmt == "columns":
        shutil.copy(raw / f"{name}.columns.toml", no_end.parent / f"{name}.columns.toml")
    no_end.write_text(text.rstrip("\n"), encoding="utf-8")  # complete, only the final line end missing
    s = msdata.load_stream(no_end)
    assert "truncated_row" not in {f.code for f in s.findings} and s.n_samples == full.n_samples


def test_a_recording_that_stops_inside_a_run_says_so(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """The sample's P01-mild with its vehicle export cut at 55 % (inside run 2): run 2 gets
    ``run_at_recording_end``, run 3 is not found; the complete recording has neither."""
    from sessions import make_session

    from msdata.pipeline import analyse_drive
    from msdata.session import load_session

    root = make_session(tmp_path / "s", ["P01-mild"])
    whole = analyse_drive(load_session(root), "P01-mild")
    assert "run_at_recording_end" not in {f.code for f in whole.findings}
    mtig = root / "raw" / "P01-mild" / "mtig.txt"
    data = mtig.read_bytes()
    mtig.write_bytes(data[: int(len(data) * 0.55)])
    res = analyse_drive(load_session(root), "P01-mild")
    at_end = [f for f in res.findings if f.code == "run_at_recording_end"]
    assert [f.run for f in at_end] == [2] and all(f.severity == "warning" for f in at_end)
    assert {f.run for f in res.findings if f.code == "run_not_found"} == {3}
    assert "truncated_row" in {f.code for f in res.findings}
