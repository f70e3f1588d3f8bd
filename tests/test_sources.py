"""A role from several sources (msdata.pipeline.sources): each quantity from one source, interpolated
onto the first source's timeline (linear, SLERP, anti-aliased when faster), clocks mapped per source."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from msdata import build_stream
from msdata.errors import DataQualityError
from msdata.pipeline.sources import merge_sources
from msdata.session import ClockSpec, SourceSpec, StreamSpec


def _spec(*sources: SourceSpec, quantities: tuple[str, ...] = ()) -> StreamSpec:
    return StreamSpec(
        kind="vehicle_imu",
        role=None,
        sensor="phone",
        path=Path("acc.csv"),
        quantities=quantities,
        sources=sources,
    )


def _truth(t: np.ndarray) -> tuple[np.ndarray, Rotation]:
    w = np.column_stack(
        [0.2 * np.sin(2 * np.pi * 0.3 * t), 0.1 * np.cos(2 * np.pi * 0.2 * t), 0.3 * np.sin(t)]
    )
    rot = Rotation.from_rotvec(np.column_stack([0.1 * np.sin(t), 0.05 * np.cos(0.5 * t), 0.4 * t]))
    return w, rot


def test_separate_files_at_other_rates_are_merged_onto_the_first_timeline() -> None:
    """Android-style: accelerometer at 100 Hz, gyroscope at 400 Hz with a 150 Hz vibration, orientation at
    50 Hz, one phone clock: gyro and orientation interpolated (anti-aliased, SLERP) at the
    accelerometer's samples, NaN outside a source's span."""
    ta = np.arange(0.0, 30.0, 0.01)
    tg = np.arange(0.2, 29.0, 0.0025)
    to = np.arange(0.0, 30.0, 0.02)
    acc = build_stream(name="acc", t_s=ta, acc=np.tile([0.0, 0.0, 9.81], (ta.size, 1)))
    gyr = build_stream(name="gyr", t_s=tg, gyr=_truth(tg)[0] + 0.3 * np.sin(2 * np.pi * 150 * tg)[:, None])
    ori = build_stream(name="ori", t_s=to, quat=_truth(to)[1].as_quat(), reference_frame="ENU")
    spec = _spec(
        SourceSpec(sensor="phone", path=Path("gyr.csv")), SourceSpec(sensor="phone", path=Path("ori.csv"))
    )
    m = merge_sources(spec, [acc, gyr, ori], max_gap_s=0.1)
    s = m.stream
    np.testing.assert_array_equal(s.t, ta)
    assert s.quantities == ("acc", "gyr", "orientation") and s.reference_frame == "ENU"
    assert m.provided == {"acc": "vehicle_imu", "gyr": "vehicle_imu#2", "orientation": "vehicle_imu#3"}
    inside = (ta > tg[0] + 0.3) & (ta < tg[-1] - 0.3)
    # the 150 Hz vibration above the 40 Hz anti-alias cutoff is gone, the motion stays
    np.testing.assert_allclose(s.gyr[inside], _truth(ta[inside])[0], atol=2e-3)
    assert np.isnan(s.gyr[ta < tg[0]]).all() and np.isnan(s.gyr[ta > tg[-1]]).all()
    ref = Slerp(to, _truth(to)[1])(ta[ta <= to[-1]])
    ang = np.degrees((Rotation.from_quat(s.quat[ta <= to[-1]]) * ref.inv()).magnitude())
    assert ang.max() < 1e-6
    assert {c.method for c in m.clocks.values()} == {"shared"}
    assert any(f.code == "partial_coverage" and f.stream == "vehicle_imu" for f in m.findings)


def test_a_later_source_on_its_own_clock() -> None:
    """A known offset maps the second source: its samples at own time τ happened at τ + 2 s."""
    t = np.arange(0.0, 20.0, 0.01)
    acc = build_stream(name="acc", t_s=t, acc=np.tile([0.0, 0.0, 9.81], (t.size, 1)))
    tg = np.arange(0.0, 18.0, 0.01)
    gyr = build_stream(name="gyr", t_s=tg, gyr=_truth(tg + 2.0)[0])
    spec = _spec(
        SourceSpec(sensor="phone", path=Path("g.csv"), clock=ClockSpec(method="known", offset_s=2.0))
    )
    s = merge_sources(spec, [acc, gyr]).stream
    sel = (t >= 2.0) & (t <= 19.99)
    np.testing.assert_allclose(s.gyr[sel], _truth(t[sel])[0], atol=1e-12)
    assert np.isnan(s.gyr[t < 2.0]).all()


def test_each_quantity_from_exactly_one_source() -> None:
    t = np.arange(0.0, 5.0, 0.01)
    both = build_stream(name="a", t_s=t, acc=np.zeros((t.size, 3)), gyr=np.zeros((t.size, 3)))
    motion = build_stream(
        name="m", t_s=t, gyr=np.ones((t.size, 3)), quat=np.tile([0, 0, 0, 1.0], (t.size, 1))
    )
    # first come, first served: the second source's gyro is not used, and a finding says so
    m = merge_sources(_spec(SourceSpec(sensor="p", path=Path("m.csv"))), [both, motion])
    assert m.provided["gyr"] == "vehicle_imu" and m.provided["orientation"] == "vehicle_imu#2"
    np.testing.assert_array_equal(m.stream.gyr, 0.0)
    (unused,) = [f for f in m.findings if f.code == "source_quantity_unused"]
    assert unused.severity == "info" and "gyr of source 2" in unused.message
    # chosen explicitly
    m = merge_sources(
        _spec(
            SourceSpec(sensor="p", path=Path("m.csv"), quantities=("gyr", "orientation")), quantities=("acc",)
        ),
        [both, motion],
    )
    assert m.provided["gyr"] == "vehicle_imu#2" and not m.findings
    np.testing.assert_allclose(m.stream.gyr, 1.0)
    with pytest.raises(DataQualityError, match="two sources of vehicle_imu provide 'gyr'"):
        merge_sources(_spec(SourceSpec(sensor="p", path=Path("m.csv"), quantities=("gyr",))), [both, motion])
    with pytest.raises(DataQualityError, match="lacks a quantity it is to provide"):
        merge_sources(
            _spec(SourceSpec(sensor="p", path=Path("m.csv"), quantities=("speed",))), [both, motion]
        )


def test_a_source_lacking_its_quantity_is_the_streams_missing_error() -> None:
    """A source whose ``quantities`` names one it does not have: the error of :meth:`Stream.missing`
    (the owner of "stream has no X"): the source's file as read, the field, the quantity expected, and
    what it has, motion quantities and extra channels apart (``speed`` asked, ``spd`` recorded)."""
    t = np.arange(0.0, 5.0, 0.01)
    both = build_stream(name="a", t_s=t, acc=np.zeros((t.size, 3)), gyr=np.zeros((t.size, 3)))
    gnss = build_stream(name="g", t_s=t, extras={"spd": np.ones(t.size)}).replace(source="/data/gnss.csv")
    spec = _spec(SourceSpec(sensor="p", path=Path("gnss.csv"), quantities=("speed",)))
    with pytest.raises(DataQualityError) as err:
        merge_sources(spec, [both, gnss])
    owner = gnss.missing(
        "source 2 of vehicle_imu lacks a quantity it is to provide",
        field="quantities = ['speed']",
        expected="'speed'",
    )
    assert str(err.value) == str(owner)
    assert str(err.value).startswith("/data/gnss.csv: source 2 of vehicle_imu lacks")
    assert str(err.value).endswith("expected 'speed', found extras spd.")


def test_sources_in_other_axes_are_refused() -> None:
    t = np.arange(0.0, 5.0, 0.01)
    a = build_stream(name="a", t_s=t, acc=np.zeros((t.size, 3)), sensor_axes="FLU")
    g = build_stream(name="g", t_s=t, gyr=np.zeros((t.size, 3)), sensor_axes="FRD")
    with pytest.raises(DataQualityError, match="are in different axes"):
        merge_sources(_spec(SourceSpec(sensor="p", path=Path("g.csv"))), [a, g])
    e = build_stream(name="e", t_s=t, gyr=np.zeros((t.size, 3)), vector_frame="earth")
    with pytest.raises(DataQualityError, match="vector frames"):
        merge_sources(_spec(SourceSpec(sensor="p", path=Path("g.csv"))), [a, e])


def test_a_course_is_interpolated_the_short_way_round() -> None:
    """A GNSS course at 1 Hz turning through north (350° → 10°) merged at 100 Hz passes 0°, not 180°;
    invalid courses (negative) stay invalid."""
    t = np.arange(0.0, 10.0, 0.01)
    acc = build_stream(name="acc", t_s=t, acc=np.tile([0.0, 0.0, 9.81], (t.size, 1)))
    tl = np.arange(0.0, 10.0, 1.0)
    course = np.mod(340.0 + 5.0 * tl, 360.0)
    course[-1] = -1.0
    loc = build_stream(name="loc", t_s=tl, extras={"course": course}, extras_units={"course": "deg"})
    s = merge_sources(_spec(SourceSpec(sensor="p", path=Path("loc.csv"))), [acc, loc]).stream
    c = s.extras["course"]
    ok = t <= 8.0
    expected = np.mod(340.0 + 5.0 * t[ok], 360.0)
    np.testing.assert_allclose(np.cos(np.radians(c[ok])), np.cos(np.radians(expected)), atol=1e-9)
    np.testing.assert_allclose(np.sin(np.radians(c[ok])), np.sin(np.radians(expected)), atol=1e-9)
    assert np.isnan(c[t > 8.0]).all() and s.extras_units["course"] == "deg"
