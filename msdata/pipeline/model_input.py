"""The SVC model's input on the grid, shared by the run-metrics and drive-model stages.

Both stages read the same head input over a span of the common grid: the samples of a run window
(:func:`run_slice`), the head-frame input of the model (:class:`HeadInput`, :func:`head_input`) and why
it is missing when it is (:func:`why_head_invalid`). This module sits below both stages, so neither
imports the other.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from msdata._arrays import finite_rows
from msdata.metrics import fill_nan
from msdata.schema import HEAD_INPUT_COLUMNS

if TYPE_CHECKING:
    from msdata.frames import HeadFrames, VehicleFrames
    from msdata.segment import RunSegment

__all__ = ["HeadInput", "head_input", "run_slice", "why_head_invalid"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class HeadInput:
    """The SVC model's input over a span of ``n`` grid samples, in head axes (x forward, y left, z up, of
    the head), SI units. Masked samples are bridged linearly per component (edges held,
    :func:`msdata.metrics.fill_nan`), so every array is finite wherever the span has one valid sample.

    Attributes
    ----------
    omega
        Head angular velocity with respect to the earth, (n, 3), rad/s, head axes (right-handed: > 0 about
        +x rolls the head right side down).
    f
        Specific force (gravito-inertial acceleration, gravity included: ``f = a − g⃗`` with ``g⃗``
        pointing down), (n, 3), m/s², head axes; a head at rest has ``f = g``.
    g
        Gravity, pointing up, in head axes, (n, 3), m/s²: ``head_from_earth · (0, 0, g)`` with the local
        gravity g (:func:`msdata.pipeline.frames.gravity_in_head`); the model's initial rest is ``g[0]``.
    valid
        (n,) bool: the samples where ω, f, g and the head roll were all finite before the bridging.
    """

    omega: FloatArray
    f: FloatArray
    g: FloatArray
    valid: NDArray[np.bool_]

    @property
    def n(self) -> int:
        """The number of samples."""
        return int(self.valid.size)

    def signal_columns(self) -> dict[str, FloatArray]:
        """The model-input columns of a signals table (:data:`msdata.schema.HEAD_INPUT_COLUMNS`: ω, then
        f, then g, x, y, z each) → their samples."""
        out: dict[str, FloatArray] = {}
        for key, x in (("omega", self.omega), ("f", self.f), ("g", self.g)):
            out.update({c: x[:, j] for j, c in enumerate(HEAD_INPUT_COLUMNS[key])})
        return out

    def starts(self, other: HeadInput) -> bool:
        """Whether this input is the first samples of ``other`` (ω, f, g equal sample by sample)."""
        n = self.n
        pairs = ((self.omega, other.omega), (self.f, other.f), (self.g, other.g))
        return all(np.array_equal(a, b[:n]) for a, b in pairs)


def run_slice(t: FloatArray, seg: RunSegment) -> slice:
    """The grid samples of a run: every t with start_s ≤ t ≤ end_s (both edges inclusive, 1 ns tolerance)."""
    i0 = int(np.searchsorted(t, seg.start_s - 1e-9, side="left"))
    i1 = int(np.searchsorted(t, seg.end_s + 1e-9, side="right"))
    return slice(i0, i1)


def head_input(hf: HeadFrames, gravity: FloatArray, sl: slice) -> HeadInput:
    """The model input over ``sl``: ω and f of the head frames ``hf`` and the gravity in head axes
    ``gravity`` ((n, 3), m/s², on the grid), masked samples bridged linearly, and the valid mask (a
    sample is valid where ω, f, gravity and the head roll are all finite)."""
    om, f, g = hf.omega[sl], hf.f[sl], gravity[sl]
    valid = finite_rows(om) & finite_rows(f) & finite_rows(g)
    valid &= np.isfinite(hf.roll_rad[sl])
    return HeadInput(omega=fill_nan(om), f=fill_nan(f), g=fill_nan(g), valid=valid)


def why_head_invalid(vehicle: VehicleFrames, head: HeadFrames, gravity: FloatArray, sl: slice) -> str:
    """Which head input is missing over most of ``sl`` and why, as a clause for the ``head_coverage``
    messages (``""`` when each is valid on at least half of it)."""
    inputs = {
        "head roll": head.roll_rad[sl][:, None],
        "head angular velocity ω": head.omega[sl],
        "head specific force f": head.f[sl],
        "gravity in head axes": gravity[sl],
    }
    missing = [k for k, v in inputs.items() if v.size and finite_rows(v).mean() < 0.5]
    if not missing:
        return ""
    why = f": {', '.join(missing)} NaN"
    if (
        "head roll" in missing
        and not np.isfinite(vehicle.roll_rad[sl]).any()
        and vehicle.orientation_source == "level"
    ):
        why += (
            " (the model needs a vehicle orientation: the vehicle IMU has none and no full gyroscope to "
            "estimate one from, and a head rigid with the car takes the vehicle's roll)"
        )
    if "head specific force f" in missing and not finite_rows(vehicle.acc[sl]).any():
        why += " (the vehicle's specific force lacks an axis: f in head axes needs all three)"
    return why
