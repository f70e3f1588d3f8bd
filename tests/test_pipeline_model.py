"""The drive-model stage (msdata.pipeline.model) on hand-made frames, against the independent SVC
reference (``tests/svc_reference.py``): the run MSI and its window check."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from svc_reference import reference_exposure

from msdata.frames import HeadFrames, VehicleFrames
from msdata.pipeline import DriveOptions
from msdata.pipeline.frames import Frames
from msdata.pipeline.model import run_drive_model
from msdata.schema import msi_column
from msdata.segment import RunSegment

G = 9.80665
FS = 50.0
SHIFT_S = 0.5
ROLL_GAIN = 0.02  # rad per m/s²: the head rolls passively, outward


def _lateral(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """a_y (m/s²) and its derivative: straight until 10 s, a gentle slalom (1 m/s², 0.5 Hz) over
    10–16 s, then a hard one (4 m/s²) over 16–22 s, straight again."""
    w = 2 * np.pi * 0.5
    amp = np.where((t >= 10.0) & (t < 16.0), 1.0, np.where((t >= 16.0) & (t < 22.0), 4.0, 0.0))
    start = np.where(t < 16.0, 10.0, 16.0)
    return amp * np.sin(w * (t - start)), amp * w * np.cos(w * (t - start))


def _frames(t: np.ndarray) -> Frames:
    """A level car and a head rolled by φ = ROLL_GAIN·a_y: ω = (φ̇, 0, 0), f = R_x(φ)ᵀ (0, a_y, g) in
    head axes, gravity in head axes (0, g sin φ, g cos φ)."""
    n = t.size
    a_y, da_y = _lateral(t)
    phi, dphi = ROLL_GAIN * a_y, ROLL_GAIN * da_y
    acc = np.column_stack([np.zeros(n), a_y, np.full(n, G)])
    ident = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
    vehicle = VehicleFrames(t, ident, acc, np.zeros((n, 3)), np.zeros(n))
    earth_from_head = Rotation.from_euler("x", phi[:, None])
    q = earth_from_head.as_quat()
    f = earth_from_head.apply(acc, inverse=True)
    omega = np.column_stack([dphi, np.zeros(n), np.zeros(n)])
    head = HeadFrames(t, q, q, phi, phi, omega, f, np.zeros(n), "orientation", "vehicle")
    gravity = np.column_stack([np.zeros(n), G * np.sin(phi), G * np.cos(phi)])
    return Frames(vehicle, {"passenger": head}, {"passenger": gravity})


def _reference_peak(t: np.ndarray, frames: Frames, i0: int, i1: int) -> float:
    """The MSI peak of samples [i0, i1) by the independent reference: from the rest of gravity at the
    first sample, at rest at gravity at the last one for 1500 s."""
    head, g = frames.heads["passenger"], frames.gravity["passenger"]
    assert head is not None
    sl = slice(i0, i1)
    _, peak = reference_exposure(
        t[sl] - t[i0], head.omega[sl], head.f[sl], "wada2018", g0=g[i0], rest_f=g[i1 - 1], rest_s=1500.0
    )
    return peak


def test_run_msi_window_change_is_the_largest_change_over_the_four_edge_moves() -> None:
    """The run [10, 16] s ends where the hard slalom begins, so moving its end 0.5 s outward changes the
    peak most (more than twice any other move): the window check must try each edge in both directions.
    Each moved window's peak comes from the independent reference (grid samples, both edges inclusive;
    0.5 s = 25 samples)."""
    t = np.arange(0.0, 30.0, 1 / FS)
    frames = _frames(t)
    options = DriveOptions(params=("wada2018",), rate_hz=FS, window_shift_s=SHIFT_S)
    seg = RunSegment(1, 10.0, 16.0, "windows", 6, 0.5, 0.0)
    drive = SimpleNamespace(id="d", roles=("passenger",))
    out = run_drive_model(
        drive,  # type: ignore[arg-type]
        frames,
        SimpleNamespace(segments=[seg]),  # type: ignore[arg-type]
        {(1, "passenger")},
        SimpleNamespace(stills=[], gravity_m_s2=G),  # type: ignore[arg-type]
        options,
    )
    vals = out.run_values[(1, "passenger")]
    inside = np.flatnonzero((t >= 10.0 - 1e-9) & (t <= 16.0 + 1e-9))  # both edges inclusive
    i0, i1 = int(inside[0]), int(inside[-1]) + 1
    k = round(SHIFT_S * FS)
    peak = _reference_peak(t, frames, i0, i1)
    assert vals[msi_column("run_peak", "wada2018")] == pytest.approx(peak, rel=1e-6)
    moved = {
        "start out": (i0 - k, i1),
        "start in": (i0 + k, i1),
        "end in": (i0, i1 - k),
        "end out": (i0, i1 + k),
    }
    change = {m: abs(_reference_peak(t, frames, a, b) / peak - 1.0) for m, (a, b) in moved.items()}
    assert change["end out"] > 2.0 * max(c for m, c in change.items() if m != "end out")
    expected = 100.0 * max(change.values())
    assert vals[msi_column("run_window_change", "wada2018")] == pytest.approx(expected, rel=1e-4)
    assert math.isfinite(expected) and expected > 100.0 * options.window_change_limit
    # above the limit: the finding says so (info: the statistics use the drive MSI by default)
    (finding,) = [f for f in out.findings if f.code == "msi_window_sensitive"]
    assert (finding.severity, finding.run, finding.role) == ("info", 1, "passenger")
