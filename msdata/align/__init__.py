"""Clock alignment of a drive's streams onto the vehicle IMU timeline, resampling and gaps.

The vehicle IMU clock is the reference: ``t = 0`` is the vehicle stream's ``epoch_ns``. Every other
stream is mapped onto it with

    t_ref = τ + offset_s + drift_ppm·1e-6·(τ − τ₀)

where τ is the stream's own time expressed on the vehicle epoch and τ₀ its first sample (see
``docs/session.md``). The offset (and drift) are known from the manifest, or estimated by
cross-correlating a signal both devices see (:func:`estimate_clock`):

- ``"yaw_rate"``: the angular rate about the earth vertical (from the orientation, or the gyro
  projected on the measured gravity direction). It does not depend on how a sensor is mounted.
- ``"acc"``: the norm of the specific force |f|, low-passed, mean removed. A rotation does not change
  a norm, so the head accelerometer and the vehicle IMU agree however the head tilts.

Resampling (:func:`resample`) puts a stream onto a uniform grid: an anti-alias filter when
downsampling (zero-phase 4th-order Butterworth at 0.4 × the target rate, on a uniform copy of each
contiguous segment at the native rate), linear interpolation for vectors, SLERP (SciPy ``Slerp``) for
orientation; gaps up to ``max_gap_s`` are interpolated, longer ones are masked with NaN and reported.

The package, from the top (a module imports only those below it, ``[tool.importlinter]``):

- :mod:`~msdata.align._clock`: clock mappings and their estimate;
- :mod:`~msdata.align._correlate`: the exact normalised cross-correlation, its peak, the offset of two
  signals; :mod:`~msdata.align._signals`: the shared signals; :mod:`~msdata.align._resample`: resampling
  and gaps;
- :mod:`~msdata.align._grid`: uniform grids, the zero-phase low-pass, interpolation across short holes.
"""

from __future__ import annotations

from msdata.align._clock import SIGNED_BY_AXES as SIGNED_BY_AXES
from msdata.align._clock import ClockEstimate, apply_clock, estimate_clock
from msdata.align._correlate import INVERSION_MARGIN as INVERSION_MARGIN
from msdata.align._correlate import correlation_peak, estimate_offset, normalized_xcorr
from msdata.align._grid import FloatArray as FloatArray
from msdata.align._grid import make_grid
from msdata.align._resample import resample
from msdata.align._signals import (
    SIGNALS,
    choose_signal,
    provisional_left,
    shared_signal,
    signal_problem,
    stream_speed,
)
from msdata.align._signals import Signal as Signal

__all__ = [
    "SIGNALS",
    "ClockEstimate",
    "apply_clock",
    "choose_signal",
    "correlation_peak",
    "estimate_clock",
    "estimate_offset",
    "make_grid",
    "normalized_xcorr",
    "provisional_left",
    "resample",
    "shared_signal",
    "signal_problem",
    "stream_speed",
]
