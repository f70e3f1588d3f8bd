"""The one in-memory type for a sensor stream: :class:`Stream`.

Every reader in :mod:`msdata.io` returns ``Stream`` objects built through :func:`build_stream`, so that
validation and the data-quality checks live in one place.

Conventions
-----------
- Time: ``t`` is float64 seconds since ``epoch_ns`` (an integer count of nanoseconds on the clock named
  by ``clock``; for a UTC/ROS wall clock that is ns since 1970-01-01, for a device clock it is ns since
  that device's own zero). ``t`` is strictly increasing.
- ``acc``: specific force (what an accelerometer reads, gravity included), shape (n, 3), m/s², sensor
  axes. At rest with the sensor's +z up it reads (0, 0, +9.81).
- ``gyr``: angular velocity, shape (n, 3), rad/s, sensor axes, right-handed.
- ``quat``: orientation, shape (n, 4), stored **scalar-last (x, y, z, w)** like SciPy
  (:data:`QUAT_ORDER`). It is the rotation ``reference_from_sensor``: it maps a vector given in sensor
  axes to the reference (earth) frame named by ``reference_frame`` (``"ENU"``, ``"NWU"``, ``"NED"``,
  ``"ZUP"`` = z up with an arbitrary heading, or ``"unknown"``). A row of NaN means "no orientation for
  this sample".
- ``vector_frame = "earth"`` says that ``acc`` and ``gyr`` are given in that earth frame instead of the
  sensor's axes (the drive pipeline rotates them into body axes, ``msdata.pipeline.load``).
- Any quantity may be absent (``None``) but at least one of them is present, or an extra channel (a
  GNSS log with speed and course only, to be merged into another stream as a further source).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from msdata._arrays import finite_rows
from msdata.errors import (
    DataQualityError,
    Finding,
    FormatError,
    MsdataError,
    ParameterError,
    Severity,
    describe,
)
from msdata.findings import Code

if TYPE_CHECKING:
    import pandas as pd
    from scipy.spatial.transform import Rotation

__all__ = [
    "MAX_ACC_M_S2",
    "MAX_GYR_RAD_S",
    "QUANTITIES",
    "QUAT_ORDER",
    "QUAT_UNIT_TOL",
    "RATE_TRUST",
    "REFERENCE_FRAMES",
    "VECTOR_FRAMES",
    "WALL_CLOCK_MIN_NS",
    "Stream",
    "build_stream",
    "quat_to_xyzw",
]

QUAT_ORDER = "xyzw"
"""Component order of :attr:`Stream.quat` (SciPy's scalar-last convention)."""

QUANTITIES = ("acc", "gyr", "orientation")
MAX_DUPLICATE_FRACTION = 0.05
"""Losing more than this fraction of the samples to repeated time stamps is a critical finding."""
QUAT_UNIT_TOL = 1e-6
"""Quaternions with |‖q‖ − 1| within this are kept as they are (a unit quaternion rounded to float64,
or to a logger's float32, is unit to ≈ 1e-7); farther off they are normalised."""
WALL_CLOCK_MIN_NS = 631_152_000_000_000_000
"""1990-01-01T00:00:00Z: a time earlier than this is a device counter (s since a logger's start or a
phone's reboot), not a wall clock."""
MAX_ACC_M_S2 = 1000.0
"""Largest physically possible |acc| (specific force), m/s² (≈ 100 g): larger values are masked."""
MAX_GYR_RAD_S = 100.0
"""Largest physically possible |gyr|, rad/s (≈ 5700 °/s): larger values are masked."""
REFERENCE_FRAMES = ("ENU", "NWU", "NED", "ZUP", "unknown")
"""Earth frames of an orientation: ``ZUP`` = z up, heading arbitrary (CoreMotion's XArbitraryZVertical,
Android's game rotation vector): roll and pitch against the vertical are known, the heading is not."""
EARTH_FRAMES = tuple(f for f in REFERENCE_FRAMES if f != "unknown")
"""The known earth frames of :data:`REFERENCE_FRAMES`."""
HEADING_FRAMES = tuple(f for f in EARTH_FRAMES if f != "ZUP")
"""Earth frames with a true heading (north known): a GNSS course can be used in them."""
VECTOR_FRAMES = ("sensor", "earth")
"""Axes of ``acc`` and ``gyr``: the sensor's own (default), or the earth frame ``reference_frame``."""

FloatArray = NDArray[np.float64]


def _readonly(a: FloatArray) -> FloatArray:
    v = a.view()
    v.setflags(write=False)
    return v


def quat_to_xyzw(q: ArrayLike, order: str) -> FloatArray:
    """Reorder quaternions given in ``order`` (``"wxyz"`` or ``"xyzw"``) to scalar-last x, y, z, w.

    >>> quat_to_xyzw([[1.0, 0.0, 0.0, 0.0]], "wxyz").tolist()
    [[0.0, 0.0, 0.0, 1.0]]
    """
    arr = np.asarray(q, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 4:
        raise ParameterError(
            describe("quaternions have the wrong shape", expected="(n, 4)", found=str(arr.shape))
        )
    if order == "xyzw":
        return arr
    if order == "wxyz":
        return arr[:, [1, 2, 3, 0]]
    raise ParameterError(
        describe("unknown quaternion component order", expected="'wxyz' or 'xyzw'", found=repr(order))
    )


@dataclass(frozen=True, eq=False)
class Stream:
    """One sensor stream: times, optional acc / gyr / orientation, and metadata.

    Build it with :func:`build_stream` (which cleans and checks raw reader output and records findings);
    the constructor only validates.

    Attributes
    ----------
    name
        Stream name: the ROS topic, the Xsens device id, or a name from the reader options.
    t
        Sample times, shape (n,), float64 seconds since ``epoch_ns``, strictly increasing.
    epoch_ns
        Integer nanoseconds on ``clock`` of ``t = 0``.
    acc
        Specific force, shape (n, 3), m/s², sensor axes, gravity included; or ``None``.
    gyr
        Angular velocity, shape (n, 3), rad/s, sensor axes; or ``None``.
    quat
        Orientation ``reference_from_sensor`` as quaternions, shape (n, 4), order x, y, z, w; or ``None``.
    reference_frame
        Earth frame of ``quat``: ``"ENU"``, ``"NWU"``, ``"NED"``, ``"ZUP"`` (z up, heading arbitrary) or
        ``"unknown"``.
    vector_frame
        Axes of ``acc`` and ``gyr``: ``"sensor"`` (the sensor's own, the default) or ``"earth"`` (the
        earth frame ``reference_frame``, e.g. an Android app writing world-frame values).
    sensor_axes
        Convention of the sensor's own axes where the format states one (``"FLU"`` x forward / y left /
        z up, ``"FRD"`` x forward / y right / z down), else ``"unknown"``.
    source, format, device, frame_id
        File the data came from, reader name, device id or topic, and the sensor frame id.
    clock
        Which clock the times come from, e.g. ``"header.stamp"``, ``"log_time"``, ``"SampleTimeFine"``.
    nominal_rate_hz
        Rate the file states (header, manifest or option), or ``None`` when it states none.
    extras, extras_units
        Further per-sample channels (shape (n,)), e.g. speed or packet counter, with their units.
    log
        Processing log: one line per step applied to these data.
    findings
        Data-quality findings.
    """

    name: str
    t: FloatArray
    epoch_ns: int = 0
    acc: FloatArray | None = None
    gyr: FloatArray | None = None
    quat: FloatArray | None = None
    reference_frame: str = "unknown"
    sensor_axes: str = "unknown"
    vector_frame: str = "sensor"
    source: str | None = None
    format: str = "unknown"
    device: str = ""
    frame_id: str = ""
    clock: str = "unknown"
    nominal_rate_hz: float | None = None
    extras: Mapping[str, FloatArray] = field(default_factory=dict)
    extras_units: Mapping[str, str] = field(default_factory=dict)
    log: tuple[str, ...] = ()
    findings: tuple[Finding, ...] = ()

    # ------------------------------------------------------------------ validation
    def __post_init__(self) -> None:
        where = self.source or self.name
        t = _checked_times(self.t, where)
        object.__setattr__(self, "t", _readonly(t))
        object.__setattr__(self, "epoch_ns", int(self.epoch_ns))
        for qname, width in (("acc", 3), ("gyr", 3), ("quat", 4)):
            val = getattr(self, qname)
            if val is not None:
                object.__setattr__(self, qname, _readonly(_checked_shape(val, (t.size, width), qname, where)))
        extras = {k: _readonly(_checked_shape(v, (t.size,), k, where)) for k, v in self.extras.items()}
        if self.acc is None and self.gyr is None and self.quat is None and not extras:
            raise FormatError(
                describe(
                    "stream carries no data",
                    file=where,
                    expected="at least one of acceleration, angular velocity, orientation or an extra "
                    "channel (e.g. a GNSS log's speed and course)",
                    found="none",
                )
            )
        _check_choice(self.reference_frame, REFERENCE_FRAMES, "reference frame", "reference_frame", where)
        _check_choice(self.vector_frame, VECTOR_FRAMES, "vector frame", "vector_frame", where)
        object.__setattr__(self, "extras", extras)
        object.__setattr__(self, "extras_units", dict(self.extras_units))
        object.__setattr__(self, "log", tuple(self.log))
        object.__setattr__(self, "findings", tuple(self.findings))

    # ------------------------------------------------------------------ properties
    @property
    def n_samples(self) -> int:
        """Number of samples."""
        return int(self.t.size)

    @property
    def duration_s(self) -> float:
        """Time from the first to the last sample, s."""
        return float(self.t[-1] - self.t[0])

    @property
    def start_ns(self) -> int:
        """Integer ns (on ``clock``) of the first sample."""
        return self.epoch_ns + round(float(self.t[0]) * 1e9)

    @property
    def measured_rate_hz(self) -> float:
        """Rate measured from the times: 1 / median sample interval, Hz (NaN for one sample)."""
        if self.t.size < 2:
            return float("nan")
        return float(1.0 / np.median(np.diff(self.t)))

    @property
    def rate_hz(self) -> float:
        """The nominal rate when the file states one that the times bear out (within
        :data:`RATE_TRUST` of the measured rate, as the gap check judges it), else the measured rate, Hz:
        a stated 20 Hz on an irregular 11–12 Hz log is not the log's rate (``rate_mismatch``)."""
        nominal = self.nominal_rate_hz
        if not nominal:
            return self.measured_rate_hz
        measured = self.measured_rate_hz
        if math.isfinite(measured) and not rate_trusted(nominal, measured):
            return measured
        return float(nominal)

    @property
    def quantities(self) -> tuple[str, ...]:
        """The quantities really present, among ``"acc"``, ``"gyr"``, ``"orientation"``."""
        out = []
        if self.acc is not None:
            out.append("acc")
        if self.gyr is not None:
            out.append("gyr")
        if self.quat is not None:
            out.append("orientation")
        return tuple(out)

    def missing(
        self,
        what: str,
        *,
        field: str,
        expected: str,
        fix: str | None = None,
        error: type[MsdataError] = DataQualityError,
        found: str | None = None,
    ) -> MsdataError:
        """The ``error`` to raise when this stream lacks what a step needs: ``what`` (e.g. ``"the vehicle
        IMU has no acceleration"``) in the stream's file (its source, else its name), ``field``, the
        ``expected`` quantity and ``fix``, found the :attr:`quantities` it has and its extra channels
        (or ``found``)."""
        if found is None:
            has = [f"quantities {', '.join(self.quantities)}"] if self.quantities else []
            has += [f"extras {', '.join(self.extras)}"] if self.extras else []
            found = "; ".join(has) or "no quantity"
        message = describe(
            what,
            file=self.source or self.name,
            field=field,
            expected=expected,
            found=found,
            fix=fix,
        )
        return error(message)

    def _no_orientation(self) -> MsdataError:
        return self.missing(
            "stream has no orientation",
            field="orientation",
            expected="quaternions",
            found="none",
            error=FormatError,
        )

    def rotation(self) -> Rotation:
        """Orientation as a SciPy ``Rotation`` ``reference_from_sensor`` (NaN rows raise)."""
        from scipy.spatial.transform import Rotation

        if self.quat is None:
            raise self._no_orientation()
        if not np.all(np.isfinite(self.quat)):
            raise FormatError(
                describe(
                    "orientation has missing samples",
                    file=self.source or self.name,
                    field="orientation",
                    expected="finite quaternions",
                    found=f"{int(np.sum(~finite_rows(self.quat)))} NaN rows",
                    fix="interpolate with msdata's alignment stage first",
                )
            )
        return Rotation.from_quat(self.quat)

    def quat_in(self, order: str = "wxyz") -> FloatArray:
        """The quaternions in the component order ``order`` (``"wxyz"`` or ``"xyzw"``)."""
        if self.quat is None:
            raise self._no_orientation()
        if order == "xyzw":
            return np.array(self.quat)
        if order == "wxyz":
            return np.array(self.quat[:, [3, 0, 1, 2]])
        raise ParameterError(
            describe("unknown quaternion component order", expected="'wxyz' or 'xyzw'", found=repr(order))
        )

    # ------------------------------------------------------------------ derived streams
    def replace(self, **changes: Any) -> Stream:
        """A copy with fields replaced (validated again)."""
        return dataclasses.replace(self, **changes)

    def with_log(self, *lines: str) -> Stream:
        """A copy with lines appended to the processing log."""
        return dataclasses.replace(self, log=(*self.log, *lines))

    def take(self, index: slice | NDArray[np.bool_] | NDArray[np.intp]) -> Stream:
        """A copy holding only the samples selected by ``index`` (slice, boolean mask or indices)."""

        def sel(a: FloatArray | None) -> FloatArray | None:
            return None if a is None else np.asarray(a[index])

        return dataclasses.replace(
            self,
            t=np.asarray(self.t[index]),
            acc=sel(self.acc),
            gyr=sel(self.gyr),
            quat=sel(self.quat),
            extras={k: np.asarray(v[index]) for k, v in self.extras.items()},
        )

    def between(self, t0_s: float, t1_s: float) -> Stream:
        """Samples with ``t0_s <= t <= t1_s`` (seconds on this stream's own time axis)."""
        i0, i1 = np.searchsorted(self.t, [t0_s, t1_s], side="left")
        i1 = int(np.searchsorted(self.t, t1_s, side="right"))
        return self.take(slice(int(i0), i1))

    # ------------------------------------------------------------------ views
    def to_frame(self) -> pd.DataFrame:
        """A tidy DataFrame: one row per sample, one column per variable, units in the names.

        Columns: ``t_s`` (s since ``epoch_ns``), ``time_ns`` (int64 ns on ``clock``), then
        ``acc_x_m_s2 … acc_z_m_s2`` (specific force, sensor axes), ``gyr_x_rad_s … gyr_z_rad_s``,
        ``quat_w, quat_x, quat_y, quat_z`` (rotation ``reference_from_sensor``), then the extras
        (named ``<name>_<unit>`` when the unit is known). Absent quantities have no columns.
        """
        import pandas as pd

        cols: dict[str, Any] = {
            "t_s": np.array(self.t),
            "time_ns": self.epoch_ns + np.round(np.asarray(self.t) * 1e9).astype(np.int64),
        }
        for qname, label, unit in (("acc", "acc", "m_s2"), ("gyr", "gyr", "rad_s")):
            arr = getattr(self, qname)
            if arr is not None:
                for i, ax in enumerate("xyz"):
                    cols[f"{label}_{ax}_{unit}"] = np.array(arr[:, i])
        if self.quat is not None:
            for i, comp in zip((3, 0, 1, 2), "wxyz", strict=True):
                cols[f"quat_{comp}"] = np.array(self.quat[:, i])
        for k, v in self.extras.items():
            xunit = self.extras_units.get(k)
            cols[f"{k}_{xunit}" if xunit and not k.endswith(xunit) else k] = np.array(v)
        return pd.DataFrame(cols)

    def summary(self) -> dict[str, Any]:
        """Plain-JSON summary (the per-stream object of ``msdata inspect --json``)."""
        return {
            "name": self.name,
            "n_samples": self.n_samples,
            "rate_hz": float(self.rate_hz),
            "nominal_rate_hz": float(self.nominal_rate_hz) if self.nominal_rate_hz else None,
            "duration_s": self.duration_s,
            "start_ns": self.start_ns,
            "clock": self.clock,
            "quantities": list(self.quantities),
            "findings": [
                {"severity": f.severity, "code": f.code, "message": f.message, "count": f.count}
                for f in self.findings
            ],
        }

    def __repr__(self) -> str:
        q = ", ".join(self.quantities)
        return (
            f"Stream({self.name!r}, n={self.n_samples}, {self.rate_hz:.4g} Hz, "
            f"{self.duration_s:.3f} s, [{q}], clock={self.clock!r}, "
            f"findings={len(self.findings)})"
        )


def _checked_times(t_in: ArrayLike, where: str) -> FloatArray:
    """``t`` as float64 seconds: non-empty, 1-D, finite and strictly increasing."""
    t = np.asarray(t_in, dtype=np.float64)
    if t.ndim != 1 or t.size == 0:
        raise FormatError(
            describe(
                "stream has no samples",
                file=where,
                field="time",
                expected="a non-empty 1-D time array",
                found=f"shape {t.shape}",
            )
        )
    if not np.all(np.isfinite(t)):
        bad = int(np.flatnonzero(~np.isfinite(t))[0])
        raise FormatError(
            describe(
                "stream times are not finite",
                file=where,
                field="time",
                expected="finite seconds",
                found=f"{t[bad]} at sample {bad}",
            )
        )
    dt = np.diff(t)
    if np.any(dt <= 0):
        bad = int(np.flatnonzero(dt <= 0)[0])
        raise FormatError(
            describe(
                "stream times are not strictly increasing",
                file=where,
                field="time",
                expected="t[i+1] > t[i]",
                found=f"t[{bad}] = {float(t[bad])!r}, t[{bad + 1}] = {float(t[bad + 1])!r}",
                fix="build the stream with build_stream(), which reports duplicates "
                "and can sort (allow_unsorted=True)",
            )
        )
    return t


def _checked_shape(value: ArrayLike, shape: tuple[int, ...], what: str, where: str) -> FloatArray:
    """``value`` as a float64 array of ``shape`` (one row per time sample)."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != shape:
        n = shape[0]
        expected = f"({n},)" if len(shape) == 1 else f"({n}, {shape[1]}) to match {n} time samples"
        raise FormatError(
            describe(
                "extra channel has the wrong shape" if len(shape) == 1 else f"{what} has the wrong shape",
                file=where,
                field=what,
                expected=expected,
                found=str(arr.shape),
            )
        )
    return arr


def _check_choice(value: str, allowed: Sequence[str], what: str, field_name: str, where: str) -> None:
    if value not in allowed:
        raise ParameterError(
            describe(
                f"unknown {what}",
                file=where,
                field=field_name,
                expected=" / ".join(allowed),
                found=repr(value),
            )
        )


def _count(n: int, noun: str) -> str:
    """``"1 sample"``, ``"2 samples"``."""
    return f"{n} {noun}{'' if n == 1 else 's'}"


def _has(n: int) -> str:
    return "has" if n == 1 else "have"


# ---------------------------------------------------------------------- the validating constructor
def _as_vectors(a: ArrayLike | None, width: int, n: int, what: str, where: str) -> FloatArray | None:
    if a is None:
        return None
    try:
        arr = np.asarray(a, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise FormatError(
            describe(
                f"{what} values are not numbers",
                file=where,
                field=what,
                expected="numeric values",
                found=str(err),
            )
        ) from err
    if arr.shape != (n, width):
        raise FormatError(
            describe(
                f"{what} has the wrong shape",
                file=where,
                field=what,
                expected=f"({n}, {width})",
                found=str(arr.shape),
            )
        )
    return arr


def _same_as_previous(arrays: Sequence[FloatArray | None], n: int) -> NDArray[np.bool_]:
    """Per sample: every value equals the previous sample's (NaN equal to NaN); sample 0 False. A logger
    that writes the latest value of each sensor on every row repeats a slower sensor's sample as is."""
    same = np.ones(n, dtype=bool)
    same[0] = False
    for a in arrays:
        if a is None:
            continue
        v = a.reshape(n, -1)
        eq = (v[1:] == v[:-1]) | (np.isnan(v[1:]) & np.isnan(v[:-1]))
        same[1:] &= eq.all(axis=1)
    return same


def _fmt_t(t: FloatArray, i: int) -> str:
    return f"{float(t[i]):.6g} s" if np.isfinite(t[i]) else f"sample {i + 1}"


def _mask_impossible(
    a: FloatArray, limit: float, what: str, unit: str, t: FloatArray
) -> tuple[str, int] | None:
    """Mask (NaN, in place) the samples of ``a`` with an infinite component or a norm above ``limit``;
    the finding's message and count, or ``None`` when there are none."""
    with np.errstate(over="ignore", invalid="ignore"):
        norm = np.linalg.norm(np.where(np.isnan(a), 0.0, a), axis=1)
        bad = np.isinf(a).any(axis=1) | ~np.isfinite(norm) | (norm > limit)
    if not bad.any():
        return None
    i = int(np.flatnonzero(bad)[0])
    worst = a[i][np.isfinite(a[i])]
    shown = f"{float(np.max(np.abs(worst))):.3g}" if worst.size else "inf"
    if np.isinf(a[i]).any():
        shown = "±inf" if worst.size == 0 else f"{shown} and ±inf"
    a[bad] = np.nan
    return (
        f"{int(bad.sum())} {what} samples are infinite or beyond the physical limit of {limit:g} {unit} "
        f"(the first at t = {_fmt_t(t, i)}: {shown}): masked (NaN)",
        int(bad.sum()),
    )


@dataclass
class _Build:
    """The samples :func:`build_stream` is cleaning, with the findings and log lines of its steps.

    Each step reads and replaces the arrays (``select`` keeps a subset of the samples in all of them);
    the findings are recorded in the order the steps run."""

    where: str
    t: FloatArray
    acc: FloatArray | None
    gyr: FloatArray | None
    quat: FloatArray | None
    extras: dict[str, FloatArray]
    findings: list[Finding]
    log: list[str]

    def add(self, code: Code, msg: str, count: int | None = None, severity: Severity | None = None) -> None:
        self.findings.append(code.finding(msg, count, self.where, severity=severity))

    def select(self, index: NDArray[np.bool_] | NDArray[np.intp]) -> None:
        """Keep the samples ``index`` selects (a mask or an order) in the times and every quantity."""
        self.t = self.t[index]
        self.acc = None if self.acc is None else self.acc[index]
        self.gyr = None if self.gyr is None else self.gyr[index]
        self.quat = None if self.quat is None else self.quat[index]
        self.extras = {k: v[index] for k, v in self.extras.items()}

    def present(self) -> list[FloatArray]:
        """The quantities given (acc, gyr, orientation), else the extra channels as columns."""
        present = [a for a in (self.acc, self.gyr, self.quat) if a is not None]
        if not present and self.extras:
            present = [v[:, None] for v in self.extras.values()]  # a stream of extras only (a GNSS log)
        return present

    def stream(self, name: str, epoch_ns: int, meta: Mapping[str, Any]) -> Stream:
        """The :class:`Stream` of the cleaned samples, with the findings and the log of the steps."""
        return Stream(
            name=name,
            t=self.t,
            epoch_ns=epoch_ns,
            acc=self.acc,
            gyr=self.gyr,
            quat=self.quat,
            extras=self.extras,
            log=tuple(self.log),
            findings=tuple(self.findings),
            **meta,
        )


def _times(
    t_s: ArrayLike | None, t_ns: ArrayLike | None, epoch_ns: int | None, where: str
) -> tuple[FloatArray, int]:
    """The times as float seconds since the epoch, and the epoch (integer ns)."""
    if (t_s is None) == (t_ns is None):
        raise ParameterError("build_stream needs exactly one of t_s or t_ns")
    if t_ns is not None:
        tn = np.asarray(t_ns)
        if tn.size == 0:
            raise FormatError(
                describe("no samples", file=where, field="time", expected="at least one sample", found="none")
            )
        if not np.issubdtype(tn.dtype, np.integer):
            raise ParameterError(
                describe(
                    "t_ns must be integer nanoseconds",
                    file=where,
                    field="time",
                    expected="int64",
                    found=str(tn.dtype),
                )
            )
        tn = tn.astype(np.int64)
        ep = int(tn.min()) if epoch_ns is None else int(epoch_ns)
        t = (tn - ep).astype(np.float64) / 1e9
    else:
        t = np.asarray(t_s, dtype=np.float64).copy()
        ep = 0 if epoch_ns is None else int(epoch_ns)
    if t.ndim != 1:
        raise FormatError(
            describe(
                "times have the wrong shape", file=where, field="time", expected="(n,)", found=str(t.shape)
            )
        )
    if t.size == 0:
        raise FormatError(
            describe("no samples", file=where, field="time", expected="at least one data row", found="none")
        )
    return t, ep


def _extras(extras: Mapping[str, ArrayLike] | None, n: int, where: str) -> dict[str, FloatArray]:
    """The extra channels as float arrays of shape (n,)."""
    extras_a = {k: np.asarray(v, dtype=np.float64) for k, v in (extras or {}).items()}
    for k, v in extras_a.items():
        if v.shape != (n,):
            raise FormatError(
                describe(
                    "extra channel has the wrong shape",
                    file=where,
                    field=k,
                    expected=f"({n},)",
                    found=str(v.shape),
                )
            )
    return extras_a


def _mask_impossible_values(b: _Build) -> None:
    """Mask infinite and physically impossible acc, gyr and orientation samples (``impossible_values``)."""
    for qname, a, limit in (("acc", b.acc, MAX_ACC_M_S2), ("gyr", b.gyr, MAX_GYR_RAD_S)):
        if a is not None:
            msg = _mask_impossible(a, limit, qname, "m/s²" if qname == "acc" else "rad/s", b.t)
            if msg:
                b.add(Code.IMPOSSIBLE_VALUES, msg[0], msg[1])
    q = b.quat
    if q is None:
        return
    with np.errstate(over="ignore", invalid="ignore"):
        qn = np.linalg.norm(np.where(np.isnan(q), 0.0, q), axis=1)
        zero = np.all(q == 0.0, axis=1)
        qbad = np.isinf(q).any(axis=1) | ~np.isfinite(qn) | (((qn > 2.0) | (qn < 0.5)) & ~zero)
    qbad &= ~np.isnan(q).any(axis=1)
    if qbad.any():
        i = int(np.flatnonzero(qbad)[0])
        shown = f"{float(qn[i]):.3g}" if np.isfinite(qn[i]) else "inf"
        q[qbad] = np.nan
        b.add(
            Code.IMPOSSIBLE_VALUES,
            f"{int(qbad.sum())} orientation samples are not quaternions of length 1 (the first at t = "
            f"{_fmt_t(b.t, i)}: length {shown}; expected 1, more than a factor 2 off is not rounding): "
            "masked (NaN)",
            int(qbad.sum()),
        )


def _valid_times(b: _Build) -> NDArray[np.bool_]:
    """The samples with a finite time (the others are reported, ``nan_times``, and dropped later)."""
    bad_t = ~np.isfinite(b.t)
    if bad_t.any():
        b.add(
            Code.NAN_TIMES,
            f"{int(bad_t.sum())} rows without a valid time were dropped",
            int(bad_t.sum()),
        )
    return ~bad_t


def _clean_quaternions(b: _Build) -> None:
    """All-zero quaternions mean "no orientation" (NaN; ``None`` when all are); others more than
    :data:`QUAT_UNIT_TOL` off unit length are normalised (those already unit within it are kept bit
    for bit, so that an export reads back identical)."""
    if b.quat is not None:
        zero = np.all(b.quat == 0.0, axis=1)
        if zero.any():
            b.quat[zero] = np.nan
            if zero.all():
                b.log.append("orientation: all quaternions are (0, 0, 0, 0) = not provided")
                b.quat = None
            else:
                n_zero = int(zero.sum())
                b.add(
                    Code.NO_ORIENTATION,
                    f"{_count(n_zero, 'sample')} {_has(n_zero)} an all-zero quaternion (no orientation)",
                    n_zero,
                )
    if b.quat is None:
        return
    norm = np.linalg.norm(b.quat, axis=1)
    off = np.isfinite(norm) & (np.abs(norm - 1.0) > 1e-3)
    if off.any():
        b.add(
            Code.QUAT_NOT_UNIT,
            f"{int(off.sum())} quaternions were not unit length (max |norm-1| = "
            f"{float(np.max(np.abs(norm[off] - 1))):.3g}) and were normalised",
            int(off.sum()),
        )
    renorm = np.isfinite(norm) & (norm > 0) & (np.abs(norm - 1.0) > QUAT_UNIT_TOL)
    b.quat[renorm] /= norm[renorm, None]
    if (renorm & ~off).any():
        b.log.append(
            f"orientation: {int((renorm & ~off).sum())} quaternions within 1e-3 of unit length normalised"
        )


def _missing_values(b: _Build, keep: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """Report axes not recorded, rows without any value (dropped: the returned ``keep`` excludes them)
    and samples with some NaN values (kept)."""
    present = b.present()
    if not present:
        raise FormatError(
            describe(
                "no motion quantity in the data",
                file=b.where,
                expected="acceleration, angular velocity, orientation or extra channels",
                found="none (or orientation all zero)",
            )
        )
    n = b.t.size
    for qname, a in (("acc", b.acc), ("gyr", b.gyr)):
        if a is not None:
            absent = np.isnan(a).all(axis=0)
            if absent.any() and not absent.all():
                axes = ", ".join("xyz"[j] for j in np.flatnonzero(absent))
                b.add(Code.AXIS_NOT_RECORDED, f"{qname} axis {axes} not recorded (NaN throughout)", None)
    allnan = np.ones(n, dtype=bool)
    anynan = np.zeros(n, dtype=bool)
    for a in present:
        rn = np.isnan(a)
        allnan &= rn.all(axis=1)
        # an axis that is NaN throughout is "not recorded", not missing values
        recorded = ~rn.all(axis=0) if a.shape[1] == 3 else np.ones(a.shape[1], dtype=bool)
        anynan |= rn[:, recorded].any(axis=1) if recorded.any() else rn.any(axis=1)
    nanrows = allnan & keep
    if nanrows.any():
        b.add(
            Code.NAN_ROWS,
            f"{int(nanrows.sum())} rows without any value were dropped",
            int(nanrows.sum()),
        )
        keep = keep & ~allnan
    partial = anynan & keep
    if partial.any():
        n_partial = int(partial.sum())
        b.add(
            Code.NAN_VALUES,
            f"{_count(n_partial, 'sample')} {_has(n_partial)} missing (NaN) values",
            n_partial,
        )
    return keep


def _keep(b: _Build, keep: NDArray[np.bool_]) -> None:
    """Drop the samples ``keep`` excludes; at least one must remain."""
    if not keep.all():
        b.select(keep)
    if b.t.size == 0:
        raise FormatError(
            describe(
                "no usable samples",
                file=b.where,
                expected="at least one row with a time and a value",
                found="every row empty or NaN",
            )
        )


def _order(b: _Build, allow_unsorted: bool, clock: str) -> None:
    """Backward time steps are an error, or (``allow_unsorted``) sorted and reported."""
    dt = np.diff(b.t)
    if not np.any(dt < 0):
        return
    i = int(np.flatnonzero(dt < 0)[0])
    n_back = int(np.sum(dt < 0))
    if not allow_unsorted:
        raise FormatError(
            describe(
                "times go backwards",
                file=b.where,
                field=clock,
                expected="non-decreasing times",
                found=f"{n_back} backward steps, the first from {float(b.t[i])!r} to {float(b.t[i + 1])!r} "
                f"s (sample {i + 1})",
                fix="check the time column/clock option, or pass allow_unsorted=True to "
                "sort the samples by time",
            )
        )
    b.select(np.argsort(b.t, kind="stable"))
    b.add(Code.UNSORTED_TIMES, f"{n_back} backward time steps; samples sorted by time", n_back)


def _duplicates(b: _Build) -> None:
    """Samples repeating the previous time stamp are dropped (``duplicate_times``): a warning, critical
    when the repeats with other values lose more than :data:`MAX_DUPLICATE_FRACTION` of the samples."""
    dup = np.concatenate([[False], np.diff(b.t) == 0])
    if not dup.any():
        return
    n_dup = int(dup.sum())
    same = _same_as_previous([b.acc, b.gyr, b.quat, *b.extras.values()], b.t.size)
    n_lost = int((dup & ~same).sum())
    lost = n_lost / b.t.size
    text = (
        f"{_count(n_dup, 'sample')} {'repeats' if n_dup == 1 else 'repeat'} the previous time stamp; "
        "the first was kept"
        + (f" ({n_dup - n_lost} repeat its values too: no data lost)" if n_dup > n_lost else "")
        + (f"; {n_lost} with other values are lost ({100 * lost:.1f} % of the samples)" if n_lost else "")
    )
    if lost > MAX_DUPLICATE_FRACTION:
        text += (
            f": more than {100 * MAX_DUPLICATE_FRACTION:.0f} %, the time column is too coarse for the "
            "rate (a date-time with whole seconds?). Fix: give a fine elapsed or uptime column as "
            "time.fine (docs/importers.md)"
        )
    b.add(Code.DUPLICATE_TIMES, text, n_dup, "critical" if lost > MAX_DUPLICATE_FRACTION else "warning")
    b.select(~dup)


RATE_TRUST = 0.2
"""A stated rate (``nominal_rate_hz``) more than this fraction away from the rate of the median sample
interval is not the log's: gaps are judged against the median interval instead (``rate_mismatch``)."""


def rate_trusted(nominal_hz: float, measured_hz: float) -> bool:
    """Whether a stated rate is the log's: within :data:`RATE_TRUST` of the measured (median-interval)
    rate. The one rule for the gap check and :attr:`Stream.rate_hz`."""
    return abs(measured_hz - nominal_hz) / nominal_hz <= RATE_TRUST


def _rate_checks(b: _Build, nominal: float | None, gap_factor: float) -> None:
    """Report gaps longer than ``gap_factor`` intervals (the nominal one, or the median one when there is
    no nominal rate or it is more than :data:`RATE_TRUST` off the median), a jittery rate and a rate far
    from the stated."""
    dt = np.diff(b.t)
    if dt.size < 2:
        return
    med = float(np.median(dt))
    off = abs(1.0 / med - nominal) / nominal if nominal else 0.0
    trusted = nominal is not None and nominal > 0 and rate_trusted(nominal, 1.0 / med)
    ref = 1.0 / nominal if nominal and trusted else med
    big = dt > gap_factor * ref
    if big.any():
        missing = int(np.sum(np.round(dt[big] / ref) - 1))
        b.add(
            Code.GAP,
            f"{_count(int(big.sum()), 'gap')} longer than {gap_factor:g} × the "
            + ("nominal" if trusted else "median")
            + f" sample interval {ref:.4g} s (longest {float(dt.max()):.4g} s at t = "
            f"{float(b.t[int(np.argmax(dt))]):.4g} s); about {_count(int(missing), 'sample')} missing",
            int(big.sum()),
        )
    jitter = float(np.std(dt[~big])) / med if (~big).sum() > 1 else 0.0
    if jitter > 0.1:
        b.add(
            Code.IRREGULAR_RATE,
            f"sample intervals vary by {100 * jitter:.0f} % (std/median) around {1 / med:.4g} Hz",
            None,
        )
    if nominal and off > 0.02:
        text = f"measured rate {1 / med:.4g} Hz (median interval) differs from the stated {nominal:.4g} Hz"
        if not trusted:
            text += (
                f" by more than {100 * RATE_TRUST:.0f} %: gaps are judged against the median interval; "
                "remove rate_hz (an irregular log needs none) or correct it"
            )
        b.add(Code.RATE_MISMATCH, text, None)


def _start(
    where: str,
    t_s: ArrayLike | None,
    t_ns: ArrayLike | None,
    epoch_ns: int | None,
    acc: ArrayLike | None,
    gyr: ArrayLike | None,
    quat: ArrayLike | None,
    quat_order: str,
    extras: Mapping[str, ArrayLike] | None,
    findings: Iterable[Finding],
    log: Sequence[str],
) -> tuple[_Build, int]:
    """The raw reader output checked (times, shapes; quaternions from ``quat_order`` to x, y, z, w) as
    the samples :func:`build_stream` cleans, and the epoch (integer ns)."""
    t, ep = _times(t_s, t_ns, epoch_ns, where)
    n = t.size
    quat_a = _as_vectors(quat, 4, n, "orientation", where)
    b = _Build(
        where=where,
        t=t,
        acc=_as_vectors(acc, 3, n, "acc", where),
        gyr=_as_vectors(gyr, 3, n, "gyr", where),
        quat=None if quat_a is None else quat_to_xyzw(quat_a, quat_order).copy(),
        extras=_extras(extras, n, where),
        findings=list(findings),
        log=list(log),
    )
    return b, ep


def build_stream(
    *,
    name: str,
    t_s: ArrayLike | None = None,
    t_ns: ArrayLike | None = None,
    epoch_ns: int | None = None,
    acc: ArrayLike | None = None,
    gyr: ArrayLike | None = None,
    quat: ArrayLike | None = None,
    quat_order: str = "xyzw",
    allow_unsorted: bool = False,
    gap_factor: float = 1.5,
    findings: Iterable[Finding] = (),
    log: Sequence[str] = (),
    extras: Mapping[str, ArrayLike] | None = None,
    **meta: Any,
) -> Stream:
    """Clean and check raw reader output and build a :class:`Stream` with data-quality findings.

    Give the times either as ``t_s`` (float seconds since ``epoch_ns``, default 0) or as integer
    ``t_ns`` (the epoch then defaults to the first sample, so ``t`` starts at 0 without losing
    precision). Quaternions are given in ``quat_order`` (``"wxyz"`` or ``"xyzw"``).

    What it does, each step reported as a finding (never silently):

    - rows with a NaN time are dropped (``nan_times``);
    - non-increasing times raise :class:`FormatError` naming the first offending sample, unless
      ``allow_unsorted=True`` (then the samples are sorted, ``unsorted_times``);
    - infinite values and physically impossible ones (|acc| > :data:`MAX_ACC_M_S2`, |gyr| >
      :data:`MAX_GYR_RAD_S`, infinite or overflowing quaternions) are masked (``impossible_values``);
    - rows where every quantity is NaN are dropped (``nan_rows``); remaining NaN cells are kept and
      counted (``nan_values``); all-zero quaternions become NaN ("no orientation", ``no_orientation``);
      quaternions whose norm is off by more than 1e-3 are normalised (``quat_not_unit``), those off by
      more than :data:`QUAT_UNIT_TOL` (1e-6) silently (rounding), the others kept bit for bit;
    - exactly repeated times keep the first sample (``duplicate_times``: a warning, critical when more
      than :data:`MAX_DUPLICATE_FRACTION` (5 %) of the samples are lost, i.e. repeat the time with other
      values: a time column too coarse for the rate; a sample repeated with its values, as a logger
      writing the latest value of every sensor on each row does, loses nothing);
    - sample intervals longer than ``gap_factor`` (1.5) × the nominal interval are reported (``gap``),
      × the median interval when no rate is stated or the stated one is more than :data:`RATE_TRUST`
      (20 %) off the median's; so are a jittery rate (``irregular_rate``) and a measured rate more than
      2 % from the stated one (``rate_mismatch``, naming both).

    ``meta`` holds the other :class:`Stream` fields (``source``, ``format``, ``device``, ``clock``,
    ``nominal_rate_hz``, ``reference_frame``, ...).
    """
    where = str(meta.get("source") or name)
    b, ep = _start(where, t_s, t_ns, epoch_ns, acc, gyr, quat, quat_order, extras, findings, log)
    _mask_impossible_values(b)
    keep = _valid_times(b)
    _clean_quaternions(b)  # before the NaN rows: an all-zero quaternion means "none"
    _keep(b, _missing_values(b, keep))
    _order(b, allow_unsorted, str(meta.get("clock", "time")))
    _duplicates(b)
    _rate_checks(b, meta.get("nominal_rate_hz"), gap_factor)
    return b.stream(name, ep, meta)
