"""Run segmentation: the runs of a synthetic drive are found where they were put, and on the bundled
sample session from the start of the entry ramp to the end of the exit ramp (its truth.json)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray
from scipy import signal

from msdata.segment import count_peaks, detect_runs, dominant_frequency, segment_drive
from msdata.session import RunWindowSpec, SegmentationSpec

FS = 100.0
EDGE_TOL_S = 0.1  # the edges of a detected run lie within 0.1 s of the true ones
PEAK_LEVEL = 0.3  # m/s²: lateral peaks of the low-passed a_y this large must be inside the detected run


def _drive(runs: list[tuple[float, int, float, float]], T: float = 200.0, seed: int = 0) -> tuple:
    """a_y = A sin(2π f (t − a)) over n half periods from each start a; noise, bias and vibration.

    Bursts that start and stop at full amplitude: no entry or exit ramp, so a run is the burst itself.
    """
    rng = np.random.default_rng(seed)
    t = np.arange(0, T, 1 / FS)
    ay = np.zeros_like(t)
    for a, nh, f, amp in runs:
        m = (t >= a) & (t <= a + nh / (2 * f))
        ay[m] = amp * np.sin(2 * np.pi * f * (t[m] - a))
    noisy = ay + BIAS + NOISE_SD * rng.normal(size=t.size) + VIBRATION * np.sin(2 * np.pi * 12 * t)
    return t, ay, noisy


BIAS, NOISE_SD, VIBRATION = 0.3, 0.1, 0.3  # m/s²: mounting bias, white noise σ, 12 Hz vibration amplitude


def _spectral_peak_hz(x: NDArray[np.float64], fs: float, f0: float) -> float:
    """Where |Σ (x_n − x̄) w_n e^(−j2πf n/fs)| (w: the symmetric Hann window, SciPy) is largest within
    ±30 % of f0, Hz: the peak of the continuous Hann-windowed spectrum, maximised directly (Brent)."""
    from scipy.optimize import minimize_scalar

    xc = x - x.mean()
    wx = xc * signal.windows.hann(x.size, sym=True)
    tt = np.arange(x.size) / fs
    res = minimize_scalar(
        lambda f: -abs(np.sum(wx * np.exp(-2j * np.pi * f * tt))),
        bounds=(0.7 * f0, 1.3 * f0),
        method="bounded",
        options={"xatol": 1e-9},
    )
    return float(res.x)


MILD = (0.21, 2.6)  # 0.21 Hz, ≈ 1.83 m/s² RMS
HARD = (0.37, 4.9)  # 0.37 Hz, ≈ 3.45 m/s² RMS


@pytest.mark.parametrize("cond", [MILD, HARD], ids=["mild", "hard"])
def test_detects_the_three_runs_of_a_synthetic_drive(cond: tuple[float, float]) -> None:
    f, amp = cond
    starts = [20.0, 80.0, 140.0]
    t, _ay, noisy = _drive([(a, 5, f, amp) for a in starts])
    segs = detect_runs(t, noisy)
    assert len(segs) == 3
    for s, a in zip(segs, starts, strict=True):
        end = a + 5 / (2 * f)
        assert s.start_s == pytest.approx(a, abs=0.15)
        assert s.end_s == pytest.approx(end, abs=0.15)
        assert s.peak_count == 5  # five pylons passed
        # the Hann-windowed spectrum of the clean burst peaks within 5e-5 of f (_spectral_peak_hz); the
        # detected window (edges within 0.15 s), noise, bias and vibration move it by ≤ 0.32 % here
        assert s.dominant_freq_hz == pytest.approx(f, rel=5e-3)
        # RMS of the raw record over the burst (n = 5 half periods): mean square A²/2 + 2·bias·A·(mean of
        # sin over n half periods, (1 − cos nπ)/(nπ)) + bias² + σ² + vibration²/2. Edges off by ≤ 0.15 s
        # change it by ≤ 0.6 %, the noise cross terms by ≤ 0.2 % (observed ≤ 0.45 %)
        ms = amp**2 / 2 + 2 * BIAS * amp * (1 - math.cos(5 * math.pi)) / (5 * math.pi)
        ms += BIAS**2 + NOISE_SD**2 + VIBRATION**2 / 2
        assert s.rms_lat_acc_m_s2 == pytest.approx(math.sqrt(ms), rel=0.01)


def test_speed_vetoes_lateral_motion_at_standstill() -> None:
    t, _ay, noisy = _drive([(20.0, 6, 0.3, 2.5), (80.0, 6, 0.3, 2.5)])
    speed = np.where(t < 60, 8.0, 0.0)  # the second "run" is someone rocking the parked car
    segs = detect_runs(t, noisy, speed_m_s=speed)
    assert len(segs) == 1 and segs[0].start_s == pytest.approx(20.0, abs=0.2)


def test_segment_drive_numbers_runs_and_reports_missing_and_extra() -> None:
    t, _ay, noisy = _drive([(20.0, 5, 0.3, 2.0), (70.0, 5, 0.3, 3.0), (120.0, 5, 0.3, 2.5)])
    spec = SegmentationSpec()
    segs, findings = segment_drive(t, noisy, spec, (4, 5, 6))
    assert [s.run for s in segs] == [4, 5, 6]
    assert findings[0].code == "runs_detected" and "detected 3 runs, expected 3" in findings[0].message
    segs, findings = segment_drive(t, noisy, spec, (1, 2, 3, 4))
    assert [s.run for s in segs] == [1, 2, 3]
    miss = [f for f in findings if f.code == "runs_missing"]
    assert miss and miss[0].severity == "error" and "[4]" in miss[0].message
    segs, findings = segment_drive(t, noisy, spec, (1, 2))
    assert [s.run for s in segs] == [1, 2]
    assert [round(s.start_s) for s in segs] == [70, 120]  # the weakest run is dropped, time order kept
    assert any(f.code == "runs_extra" and f.severity == "warning" for f in findings)
    t1, _ay1, noisy1 = _drive([(20.0, 5, 0.3, 2.0)], T=60.0)
    _, findings = segment_drive(t1, noisy1, spec, (1,))
    assert "detected 1 run, expected 1" in findings[0].message  # the singular for one run


def test_windows_and_whole() -> None:
    t, _ay, noisy = _drive([(20.0, 5, 0.3, 2.0)], T=60.0)
    spec = SegmentationSpec(
        method="windows", windows=(RunWindowSpec(1, 18.0, 30.0), RunWindowSpec(2, 55.0, 70.0))
    )
    segs, findings = segment_drive(t, noisy, spec, (1, 2))
    assert [(s.run, s.start_s, s.end_s) for s in segs] == [(1, 18.0, 30.0), (2, 55.0, pytest.approx(59.99))]
    assert segs[0].peak_count == 5
    codes = {f.code for f in findings}
    assert {"window_clipped", "window_no_slalom"} <= codes
    segs, _ = segment_drive(t, noisy, SegmentationSpec(method="whole"), (3,))
    assert len(segs) == 1 and segs[0].run == 3 and segs[0].start_s == 0.0


def test_a_window_labelled_as_no_slalom_has_no_warning() -> None:
    """window_no_slalom (issue 22, item 6): a warning for an unlabelled window or one labelled a slalom
    without a lateral peak, info for one whose (event-table) label names something else (braking)."""
    t, _ay, noisy = _drive([(20.0, 5, 0.3, 2.0)], T=60.0)
    for label, severity in (("", "warning"), ("Slalom 2", "warning"), ("braking", "info")):
        spec = SegmentationSpec(
            method="windows", windows=(RunWindowSpec(1, 18.0, 30.0), RunWindowSpec(2, 40.0, 55.0, label))
        )
        _, findings = segment_drive(t, noisy, spec, (1, 2))
        (none,) = [f for f in findings if f.code == "window_no_slalom"]
        assert none.severity == severity and none.run == 2, (label, none)
        assert (repr(label) in none.message) == (severity == "info")


@settings(max_examples=30, deadline=None)
@given(f=st.floats(0.1, 1.5), phase=st.floats(0, 6.28), periods=st.floats(2.5, 12.0))
def test_dominant_frequency_of_a_sinusoid(f: float, phase: float, periods: float) -> None:
    t = np.arange(0, periods / f, 1 / FS)  # a run holds at least 2.5 periods (5 pylons)
    x = np.sin(2 * np.pi * f * t + phase) + 0.5
    assert dominant_frequency(x, FS) == pytest.approx(f, rel=0.02, abs=0.005)


def test_count_peaks_counts_both_signs() -> None:
    t = np.arange(0, 10, 1 / FS)
    x = np.sin(2 * np.pi * 0.35 * t)  # 3.5 periods: 7 extremes
    idx, n = count_peaks(x, FS, threshold_m_s2=0.5)
    assert n == 7
    assert np.allclose(np.abs(x[idx]), 1.0, atol=1e-3)


# ------------------------------------------------------------------ ramped slaloms: entry to exit
def _smootherstep(u: NDArray[np.float64]) -> NDArray[np.float64]:
    u = np.clip(u, 0.0, 1.0)
    return u * u * u * (u * (6.0 * u - 15.0) + 10.0)


def _ramped_ay(
    t: NDArray[np.float64],
    entry_s: float,
    f: float,
    amp: float,
    *,
    pylons: int = 5,
    side: int = 1,
    shape: str = "path",
) -> tuple[NDArray[np.float64], float]:
    """a_y (m/s²) of a slalom through ``pylons`` pylons entered at ``entry_s``, and the end of its exit ramp.

    h = 1/(2f) is the time between pylons, the first pylon t_1 = entry + h, the last t_n; the envelope
    w rises with a smootherstep over the half period before the first pylon (the entry ramp) and falls
    over the one after the last (the exit ramp). ``shape="path"``: the lateral path is
    y = side·Y·w·cos(π (t − t_1)/h) with Y = amp/Ω² (Ω = π/h) and a_y = ÿ (as a car following it);
    ``shape="a_y"``: a_y itself is side·amp·w·cos(π (t − t_1)/h). Either way |a_y| = amp at the pylons.
    """
    h = 0.5 / f
    t1, tn = entry_s + h, entry_s + pylons * h
    w = _smootherstep((t - entry_s) / h) * (1.0 - _smootherstep((t - tn) / h))
    carrier = side * w * np.cos(math.pi * (t - t1) / h)
    if shape == "a_y":
        return amp * carrier, tn + h
    dt = float(t[1] - t[0])
    y = amp / (math.pi / h) ** 2 * carrier
    return np.gradient(np.gradient(y, dt), dt), tn + h


def _lateral_peaks(t: NDArray[np.float64], a_y: NDArray[np.float64], fs: float) -> NDArray[np.float64]:
    """Times (s) of the local extremes of |a_y| low-passed at 2 Hz (SciPy) that reach PEAK_LEVEL."""
    ok = np.isfinite(a_y)
    x = np.interp(t, t[ok], a_y[ok])
    x = signal.sosfiltfilt(signal.butter(4, 2.0, fs=fs, output="sos"), x)
    hi, _ = signal.find_peaks(x, height=PEAK_LEVEL, prominence=0.1)
    lo, _ = signal.find_peaks(-x, height=PEAK_LEVEL, prominence=0.1)
    return np.asarray(t[np.sort(np.concatenate([hi, lo]))], dtype=np.float64)


def _assert_covers(found: Any, start_s: float, end_s: float, peaks_s: NDArray[np.float64]) -> None:
    """Edges within EDGE_TOL_S of the truth; every lateral peak of the true run inside the detected one."""
    assert found.start_s == pytest.approx(start_s, abs=EDGE_TOL_S)
    assert found.end_s == pytest.approx(end_s, abs=EDGE_TOL_S)
    inside = peaks_s[(peaks_s >= start_s) & (peaks_s <= end_s)]
    assert inside.size >= 5  # at least the pylons
    assert np.all((inside >= found.start_s) & (inside <= found.end_s))


MILD_F, HARD_F = 30 / 3.6 / 40.0, 40 / 3.6 / 30.0  # v / (2 gap): 30 km/h, 20 m; 40 km/h, 15 m


@pytest.mark.parametrize("shape", ["path", "a_y"])
@pytest.mark.parametrize("scale", [0.5, 2.0], ids=["gentle", "harsh"])
@pytest.mark.parametrize(("f", "amp"), [(MILD_F, 2.6), (HARD_F, 4.9)], ids=["mild", "hard"])
def test_ramped_slaloms_are_cut_from_entry_to_exit(f: float, amp: float, scale: float, shape: str) -> None:
    rng = np.random.default_rng(7)
    t = np.arange(0.0, 120.0, 1 / FS)
    entries, sides = [10.0, 48.0, 83.0], [1, -1, 1]
    clean = np.zeros_like(t)
    ends = []
    for a, side in zip(entries, sides, strict=True):
        ay, end = _ramped_ay(t, a, f, scale * amp, side=side, shape=shape)
        clean += ay
        ends.append(end)
    noisy = clean + 0.3 + 0.1 * rng.normal(size=t.size) + 0.3 * np.sin(2 * np.pi * 12 * t)
    h = 0.5 / f
    for t_gap in (entries[1] + 3 * h, entries[2]):  # 0.3 s lost on a pylon and on the start of a ramp
        noisy[(t >= t_gap - 0.15) & (t < t_gap + 0.15)] = np.nan
    segs = detect_runs(t, noisy)
    assert len(segs) == 3
    peaks = _lateral_peaks(t, clean, FS)
    for s, a, e in zip(segs, entries, ends, strict=True):
        _assert_covers(s, a, e, peaks)
        # the ramps shape the spectrum: a ramped run's Hann-windowed spectrum peaks 1.7 % above f (path)
        # or 0.4 % below it (a_y), so the reference is that peak of the clean run over its true window;
        # the detected window, noise and gaps move it by ≤ 0.14 % here
        ref = _spectral_peak_hz(clean[(t >= a) & (t <= e)], FS, f)
        assert s.dominant_freq_hz == pytest.approx(ref, rel=3e-3)


@pytest.mark.parametrize("pylons", [3, 4, 7])
@pytest.mark.parametrize("shape", ["path", "a_y"])
@pytest.mark.parametrize(("f", "amp"), [(MILD_F, 2.6), (HARD_F, 4.9)], ids=["mild", "hard"])
def test_slaloms_of_other_pylon_counts_are_cut_from_entry_to_exit(
    f: float, amp: float, shape: str, pylons: int
) -> None:
    """Not only five pylons: with 3, 4 or 7 the run is still [first pylon − h, last pylon + h] (3 is the
    fewest the rhythm rule accepts; the peak rule would start and end it up to 0.6 s away), and its
    peak count is that of SciPy's peaks of the clean a_y low-passed at 2 Hz reaching a quarter of the
    largest (count_peaks's definition) within the true window."""
    rng = np.random.default_rng(5)
    t = np.arange(0.0, 60.0, 1 / FS)
    clean, end = _ramped_ay(t, 8.0, f, amp, pylons=pylons, shape=shape, side=-1)
    noisy = clean + BIAS + NOISE_SD * rng.normal(size=t.size) + VIBRATION * np.sin(2 * np.pi * 12 * t)
    segs = detect_runs(t, noisy)
    assert len(segs) == 1
    s = segs[0]
    assert s.start_s == pytest.approx(8.0, abs=EDGE_TOL_S)
    assert s.end_s == pytest.approx(end, abs=EDGE_TOL_S)
    x = signal.sosfiltfilt(signal.butter(4, 2.0, fs=FS, output="sos"), clean)
    inside = (t >= 8.0) & (t <= end)
    level = 0.25 * float(np.max(np.abs(x[inside])))
    peaks = np.concatenate([signal.find_peaks(x, height=level)[0], signal.find_peaks(-x, height=level)[0]])
    assert s.peak_count == int(np.sum(inside[peaks])) >= pylons
    lateral = _lateral_peaks(t, clean, FS)
    lateral = lateral[(lateral >= 8.0) & (lateral <= end)]
    assert lateral.size >= pylons and np.all((lateral >= s.start_s) & (lateral <= s.end_s))


@settings(max_examples=25, deadline=None)
@given(
    speed=st.floats(7.0, 12.0),
    gap=st.floats(14.0, 22.0),
    amp=st.floats(1.3, 8.0),
    side=st.sampled_from([-1, 1]),
    shape=st.sampled_from(["path", "a_y"]),
    noise_frac=st.floats(0.1, 1.0),
    bias=st.floats(-0.5, 0.5),
    seed=st.integers(0, 2**16),
)
def test_ramped_slalom_edges_do_not_depend_on_amplitude_or_noise(
    speed: float, gap: float, amp: float, side: int, shape: str, noise_frac: float, bias: float, seed: int
) -> None:
    """Any slalom frequency (0.16–0.43 Hz), pylon |a_y| of 1.3–8 m/s², white noise (100 Hz) of σ up to
    0.2 m/s² for a path with smootherstep ramps, up to 0.1 m/s² for an a_y with them (whose first
    third of the ramp is flatter: at 1 m/s² and 0.2 m/s² noise it is taken for straight driving)."""
    f = speed / (2 * gap)
    t = np.arange(0.0, 40.0, 1 / FS)
    clean, end = _ramped_ay(t, 8.0, f, amp, side=side, shape=shape)
    rng = np.random.default_rng(seed)
    noise = noise_frac * (0.2 if shape == "path" else 0.1)
    noisy = clean + bias + noise * rng.normal(size=t.size) + 0.3 * np.sin(2 * np.pi * 12 * t)
    segs = detect_runs(t, noisy)
    assert len(segs) == 1
    _assert_covers(segs[0], 8.0, end, _lateral_peaks(t, clean, FS))


@pytest.mark.parametrize("scale", [0.5, 1.0, 2.0], ids=["gentle", "nominal", "harsh"])
@pytest.mark.parametrize(("speed", "gap"), [(30 / 3.6, 20.0), (40 / 3.6, 15.0)], ids=["mild", "hard"])
def test_vehicle_model_slalom_is_cut_from_entry_to_exit(speed: float, gap: float, scale: float) -> None:
    """The preview driver of msdata.simulate steers before the path leaves the straight line (a_y
    leaves its quiet level ≈ 0.3–0.5 s early): the run still starts where the path's entry ramp does."""
    from msdata.simulate.vehicle import simulate_slalom, slalom_amplitude_m

    m = simulate_slalom(
        speed,
        gap,
        n_pylons=5,
        amplitude_m=scale * slalom_amplitude_m(speed, gap),
        lead_in_m=6.0 * speed,
        lead_out_s=6.0,
        first_side=-1,
        rate_hz=FS,
    )
    assert m.track is not None
    start = float(np.interp(m.track.start_x_m, m.x_m, m.t))
    end = float(np.interp(m.track.end_x_m, m.x_m, m.t))
    clean = np.asarray(m.acc[:, 1], dtype=np.float64)
    rng = np.random.default_rng(3)
    noisy = clean - 0.2 + 0.1 * rng.normal(size=clean.size) + 0.3 * np.sin(2 * np.pi * 12 * m.t)
    segs = detect_runs(m.t, noisy)
    assert len(segs) == 1
    _assert_covers(segs[0], start, end, _lateral_peaks(m.t, clean, FS))
    assert segs[0].peak_count == 7  # five pylons, the entry and the exit half-wave


def test_count_peaks_keeps_entry_and_exit_half_waves_but_not_the_counter_swing() -> None:
    h = 1.5
    t = np.arange(0.0, 9 * h, 1 / FS)
    lobe_amp = [0.1, -0.6, 1.0, -1.0, 1.0, -1.0, 1.0, -0.4, 0.0]  # counter-swing, entry, 5 pylons, exit
    x = np.concatenate([a * np.sin(np.pi * np.arange(0.0, h, 1 / FS) / h) for a in lobe_amp])[: t.size]
    _, n = count_peaks(x, FS, threshold_m_s2=0.05)
    assert n == 7
    _, n_half = count_peaks(x, FS, threshold_m_s2=0.05, rel_height=0.5)
    assert n_half == 6


# ------------------------------------------------------------------ the bundled sample session
def test_sample_session_runs_cover_entry_to_exit(sample_session: Path) -> None:
    """Every auto-segmented run of the sample: edges within 0.1 s of truth.json's run windows, and every
    lateral peak of a_y (vehicle IMU rotated by the true mounting) inside the true window is kept."""
    from scipy.spatial.transform import Rotation

    from msdata.frames import flu_from_axes
    from msdata.io import load_stream
    from msdata.pipeline import analyse_drive, resolve_options
    from msdata.session import load_session

    session = load_session(sample_session)
    truth = json.loads((sample_session / "truth.json").read_text(encoding="utf-8"))["drives"]
    auto = [d for d in session.drives if session.drive(d).segmentation.method == "auto"]
    assert len(auto) >= 10
    for drive in auto:
        tr = truth[drive]
        res = analyse_drive(session, drive, resolve_options(session, svc=False))
        windows = sorted(tr["run_windows_s"], key=lambda w: w["start_s"])
        assert list(res.runs.run) == [w["run"] for w in windows], drive  # as many runs as driven
        assert not {f.code for f in res.findings} & {"runs_extra", "runs_missing"}, drive
        v = load_stream(sample_session / tr["vehicle_file"])
        q = tr["mountings"]["vehicle_imu"]["quat_wxyz"]  # vehicle_from_sensor (FLU sensor axes), w x y z
        mount = Rotation.from_quat([q[1], q[2], q[3], q[0]])
        a_y = (mount * flu_from_axes(v.sensor_axes)).apply(np.array(v.acc))[:, 1]
        fs = 1.0 / float(np.median(np.diff(v.t)))
        tu = np.arange(v.t[0], v.t[-1], 1 / fs)
        peaks = _lateral_peaks(tu, np.interp(tu, v.t, a_y), fs)
        for w, row in zip(windows, res.runs.itertuples(), strict=True):
            _assert_covers(row, w["start_s"], w["end_s"], peaks)
