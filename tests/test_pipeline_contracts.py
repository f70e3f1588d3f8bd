"""The typed contracts between the pipeline's stages (issue 24 item 3): the model's head input
(:class:`msdata.pipeline.model_input.HeadInput`) against closed forms on a synthetic head, the column
tuples the stages take from :mod:`msdata.schema` instead of matching names by substring, the clocks
stage's failure as its own result, and the recording figure's head panel picked by its owner's names."""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from msdata import build_stream, schema
from msdata.errors import DataQualityError
from msdata.frames import HeadFrames
from msdata.pipeline import DriveOptions
from msdata.pipeline.clocks import Aligned, ClockFailure, align_streams
from msdata.pipeline.frames import gravity_in_head, vehicle_frames
from msdata.pipeline.load import Loaded
from msdata.pipeline.model_input import HeadInput, head_input

G = 9.80665
FS = 50.0
AMP_RAD = 0.2  # head roll amplitude
F_HZ = 0.4


def _rolling_head(n: int = 500) -> tuple[HeadFrames, np.ndarray, np.ndarray]:
    """A head rolling φ(t) = A sin(2π f t) about its forward axis in a car standing still: ω = (φ̇, 0, 0)
    rad/s, f = gravity in head axes = (0, g sin φ, g cos φ) m/s² (φ > 0 right side down: the left, +y,
    axis tilts up). Returns the frames, the grid and φ."""
    t = np.arange(n) / FS
    w = 2 * np.pi * F_HZ
    phi = AMP_RAD * np.sin(w * t)
    q = Rotation.from_euler("x", phi[:, None]).as_quat()
    omega = np.column_stack([AMP_RAD * w * np.cos(w * t), np.zeros(n), np.zeros(n)])
    f = np.column_stack([np.zeros(n), G * np.sin(phi), G * np.cos(phi)])
    hf = HeadFrames(t, q, q, phi, phi, omega, f, np.zeros(n), "orientation", "vehicle")
    return hf, t, phi


def test_head_input_fields_shapes_and_units_against_the_closed_form() -> None:
    hf, t, phi = _rolling_head()
    g = gravity_in_head(hf.earth_from_head, G)
    sl = slice(100, 400)
    inp = head_input(hf, g, sl)
    assert isinstance(inp, HeadInput) and inp.n == 300
    for x in (inp.omega, inp.f, inp.g):
        assert x.shape == (300, 3) and x.dtype == np.float64
    assert inp.valid.shape == (300,) and inp.valid.dtype == np.bool_ and inp.valid.all()
    w = 2 * np.pi * F_HZ
    tt, pp = t[sl], phi[sl]
    # gravity, pointing up, in head axes: R_x(φ)ᵀ (0, 0, g), magnitude g (m/s²)
    np.testing.assert_allclose(inp.g, np.column_stack([0 * pp, G * np.sin(pp), G * np.cos(pp)]), atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(inp.g, axis=1), G, rtol=1e-14)
    # ω in rad/s (about +x, the forward axis); f of a head at rest equals gravity
    np.testing.assert_allclose(inp.omega[:, 0], AMP_RAD * w * np.cos(w * tt), rtol=1e-12)
    np.testing.assert_allclose(inp.f, inp.g, atol=1e-12)


def test_head_input_bridges_masked_samples_linearly_and_marks_them() -> None:
    hf, _, _ = _rolling_head()
    g = gravity_in_head(hf.earth_from_head, G)
    hf.omega[205:210] = np.nan  # ω masked
    hf.roll_rad[250] = np.nan  # the head roll masked: the sample is not valid either
    inp = head_input(hf, g, slice(200, 300))
    assert np.flatnonzero(~inp.valid).tolist() == [5, 6, 7, 8, 9, 50]
    assert np.isfinite(inp.omega).all()
    a, b = hf.omega[204], hf.omega[210]
    expected = a + (b - a) * (np.arange(1, 6) / 6)[:, None]  # the straight line between the neighbours
    np.testing.assert_allclose(inp.omega[5:10], expected, rtol=1e-12)
    np.testing.assert_array_equal(inp.f[50], hf.f[250])  # a masked roll leaves ω, f and g as they are


def test_head_input_is_frozen_its_columns_follow_the_schema_and_prefixes_are_recognised() -> None:
    hf, _, _ = _rolling_head()
    g = gravity_in_head(hf.earth_from_head, G)
    inp = head_input(hf, g, slice(0, 300))
    with pytest.raises(dataclasses.FrozenInstanceError):
        inp.omega = inp.f  # type: ignore[misc]
    cols = inp.signal_columns()
    assert list(cols) == [c for key in ("omega", "f", "g") for c in schema.HEAD_INPUT_COLUMNS[key]]
    np.testing.assert_array_equal(cols[schema.HEAD_INPUT_COLUMNS["g"][2]], inp.g[:, 2])
    assert head_input(hf, g, slice(0, 120)).starts(inp)
    assert not head_input(hf, g, slice(1, 120)).starts(inp)
    hf.f[119] = np.nan  # bridged from its neighbours in the long input, held from the left in the short one
    assert not head_input(hf, g, slice(0, 120)).starts(head_input(hf, g, slice(0, 300)))


def test_head_metric_columns_are_the_head_columns_of_the_metrics_table() -> None:
    """The tuple that replaced ``"head" in c`` over METRIC_COLUMNS: those names (without the head-roll
    zero, a label) plus the lag and peak of the head-roll cross-correlation, in the table's order, and
    every column the head-roll metrics fill."""
    from msdata.metrics import head_roll_metrics

    old = [c for c in schema.METRIC_COLUMNS if "head" in c and c != schema.HEAD_ROLL_ZERO]
    lag = [schema.XCORR_LAG_S, schema.XCORR_PEAK]
    assert sorted(schema.HEAD_METRIC_COLUMNS) == sorted([*old, *lag])
    assert list(schema.HEAD_METRIC_COLUMNS) == [c for c in schema.METRIC_COLUMNS if c in [*old, *lag]]
    t = np.arange(500) / FS
    a_y = np.sin(2 * np.pi * F_HZ * t)
    assert set(head_roll_metrics(a_y, 0.01 * a_y, 0.005 * a_y, FS)) <= set(schema.HEAD_METRIC_COLUMNS)


def test_run_statistic_msi_is_what_the_exposures_table_does_not_hold() -> None:
    rest = tuple(q for q in schema.STATISTIC_MSI if q not in schema.EXPOSURE_MSI)
    assert rest == schema.RUN_STATISTIC_MSI


def _loaded(vehicle: object | None) -> Loaded:
    streams = {} if vehicle is None else {"vehicle_imu": vehicle}
    spec = SimpleNamespace(role=None, kind="vehicle_imu")
    return Loaded(specs={"vehicle_imu": spec}, streams=streams)  # type: ignore[dict-item, arg-type]


@pytest.mark.parametrize(
    ("samples", "why"), [(0, "could not be read"), (1, "holds < 2 samples")], ids=["missing", "short"]
)
def test_an_unusable_vehicle_imu_is_the_clock_stages_own_result(samples: int, why: str) -> None:
    """The clocks stage returns its failure with its findings and leaves the load stage's result as it
    was (it used to append to ``loaded.findings``)."""
    t = np.arange(samples) / FS
    vehicle = build_stream(name="v", t_s=t, acc=np.zeros((samples, 3))) if samples else None
    loaded = _loaded(vehicle)
    out = align_streams(SimpleNamespace(id="d"), loaded, DriveOptions())  # type: ignore[arg-type]
    assert isinstance(out, ClockFailure) and not isinstance(out, Aligned)
    assert [f.code for f in out.findings] == ["drive_not_analysed"] and why in out.findings[0].message
    assert out.findings[0].drive == "d" and out.findings[0].stream == "vehicle_imu"
    assert loaded.findings == []


def test_the_vehicle_frames_need_an_acceleration() -> None:
    t = np.arange(100) / FS
    gyr_only = build_stream(name="v", t_s=t, gyr=np.zeros((100, 3)))
    aligned = Aligned(t, FS, {"vehicle_imu": gyr_only}, {})
    mountings = SimpleNamespace(rotations={"vehicle_imu": Rotation.identity()}, vehicle_acc=None)
    with pytest.raises(DataQualityError, match="no acceleration") as err:
        vehicle_frames(aligned, mountings)  # type: ignore[arg-type]
    assert "acc" in str(err.value) and "specific force (m/s²)" in str(err.value)


def test_the_recording_figure_colours_each_roles_head_roll_and_says_so() -> None:
    import matplotlib.pyplot as plt
    import pandas as pd

    from msdata.report._figures import ROLE_COLORS
    from msdata.report._recording import plot_recording

    t = np.arange(0.0, 30.0, 0.1)
    nan = np.full(t.size, np.nan)
    sig = pd.DataFrame({"t_s": t} | {c: nan for c in schema.OVERVIEW_COLUMNS if c != "t_s"})
    sig[schema.VEHICLE_ACC_Y_M_S2] = np.sin(t)
    sig[schema.overview_head_roll_column("passenger")] = np.cos(t)
    fig = plot_recording(sig, [], [], title="t")
    texts = " ".join(x.get_text() for x in fig.texts)
    assert "Head roll: blue = driver, red = passenger." in texts
    colours = [line.get_color() for ax in fig.axes for line in ax.get_lines()]
    assert colours == ["k", ROLE_COLORS["passenger"]]
    plt.close(fig)
    sig[schema.overview_head_roll_column("passenger")] = nan
    fig = plot_recording(sig, [], [], title="t")
    assert "Head roll:" not in " ".join(x.get_text() for x in fig.texts)
    plt.close(fig)
