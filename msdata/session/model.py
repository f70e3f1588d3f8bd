"""The session model: what a validated ``session.toml`` is (:class:`Session`, :class:`DriveSpec`,
:class:`StreamSpec`, :class:`SensorSpec`, :class:`Participant`, ...), plain frozen dataclasses
(picklable) with resolved absolute paths, and the vocabularies of the manifest's keys.

Rotations given in the manifest (mountings) are ``vehicle_from_sensor`` for the vehicle IMU and
``head_from_sensor`` for head sensors, stored as scalar-last quaternions and returned as SciPy
``Rotation`` objects by :meth:`Mounting.rotation`. Nothing here reads a manifest:
:mod:`msdata.session.manifest` builds these objects.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final, Literal

import numpy as np

from msdata.errors import ParameterError, describe
from msdata.ratings import RatingsSpec
from msdata.schema import STATISTIC_MSI, STATISTIC_MSI_ALIASES
from msdata.session.wording import _hint

if TYPE_CHECKING:
    from scipy.spatial.transform import Rotation


SENSOR_KINDS = ("vehicle_imu", "head_orientation", "head_acc")

ROLES = ("driver", "passenger")

CLOCK_METHODS = ("shared", "known", "start", "xcorr")

CLOCK_SIGNALS = ("auto", "yaw_rate", "acc", "a_y", "speed")
"""Signals that ``clock = { method = "xcorr", signal = ... }`` cross-correlates
(:func:`msdata.align.shared_signal`)."""

SensorKind = Literal["vehicle_imu", "head_orientation", "head_acc"]

HEAD_ROLL_RMS = ("auto", "absolute", "demeaned")
"""``[analysis] head_roll_rms``: the RMS head roll the statistics use (``"auto"``: ``"demeaned"`` when any
head mounting of the session is estimated from still periods, ``"absolute"`` otherwise)."""

MSI_QUANTITIES = (*STATISTIC_MSI, *STATISTIC_MSI_ALIASES)
"""``[analysis] msi_quantity``: the MSI the statistics and figures use."""

XCORR_QUARTER_PERIOD: Final = "quarter_period"
"""``[analysis] xcorr_max_lag_s`` default: the head-roll vs a_y lag is searched within ± a quarter of the
run's dominant period (capped at 1 s; 1 s when the dominant frequency is undefined). A number instead
is a fixed range, s."""

FIT_MISC_BY = ("participant", "role")
"""``[analysis] fit_misc_by``: one personal MISC model per participant (over all their drives), or one per
participant × role (so that drivers and passengers can be compared)."""

SOURCE_QUANTITIES = ("acc", "gyr", "orientation")
"""The motion quantities a source of a role can provide (any other name in ``quantities`` is an extra
channel, e.g. ``"speed"``)."""

MOUNTING_ESTIMATE: Final = "estimate"
"""``mounting = "estimate"`` in the manifest: a mounting estimated per drive from its still periods (the
:attr:`Mounting.kind` of such a mounting; the clocks stage passes it for the rotation not yet estimated,
:func:`msdata.align.shared_signal`). The one spelling of that word in msdata's code."""

WINDOW_ORIGINS = ("timeline", "file_start", "vehicle_start", "utc")
"""Time origins of manifest windows: the vehicle IMU timeline (``t = 0`` at its epoch, the default), the
first sample of the vehicle IMU file, the moment the vehicle starts moving (the end of its first still
period), or absolute UTC."""


def stream_label(kind: str, role: str | None, *, source: int = 0) -> str:
    """The label of a drive's stream: ``"vehicle_imu"`` or e.g. ``"head_orientation[driver]"``; with
    ``source`` ≥ 1, the label of the role's further source ``source + 1`` (a role from several sources).

    >>> stream_label("head_acc", "passenger"), stream_label("vehicle_imu", None, source=1)
    ('head_acc[passenger]', 'vehicle_imu#2')
    """
    label = kind if role is None else f"{kind}[{role}]"
    return label if source == 0 else f"{label}#{source + 1}"


@dataclass(frozen=True)
class Mounting:
    """A mounting rotation: ``vehicle_from_sensor`` (vehicle IMU) or ``head_from_sensor`` (head sensors).

    Attributes
    ----------
    kind
        ``"identity"``, ``"rotation"`` (given in the manifest), ``"estimate"`` (estimated per drive from
        every still period of the drive, :func:`msdata.frames.estimate_mounting`) or ``"calibration"``
        (estimated from a declared calibration posture: the head held upright, facing forward, during
        ``calibration_s``; the head-roll zero is then declared, not assumed).
    quat_xyzw
        The rotation as a unit quaternion, scalar last (x, y, z, w); ``None`` when estimated.
    spec
        The manifest text it came from (for logs and provenance).
    calibration_s
        ``(start_s, end_s)`` of the calibration posture on the vehicle timeline (``"calibration"`` only).
    """

    kind: Literal["identity", "rotation", "estimate", "calibration"] = "identity"
    quat_xyzw: tuple[float, float, float, float] | None = (0.0, 0.0, 0.0, 1.0)
    spec: str = "identity"
    calibration_s: tuple[float, float] | None = None

    @property
    def estimate(self) -> bool:
        """True when the rotation is to be estimated from the data (still periods or a calibration)."""
        return self.kind in (MOUNTING_ESTIMATE, "calibration")

    @property
    def zero_declared(self) -> bool:
        """True when the head-roll zero is known: a given rotation or a declared calibration posture
        (an ``"estimate"`` takes the resting posture in the still periods as upright)."""
        return self.kind != MOUNTING_ESTIMATE

    def rotation(self) -> Rotation:
        """The mounting as a SciPy ``Rotation`` (raises for ``"estimate"``: estimate it first)."""
        from scipy.spatial.transform import Rotation

        if self.quat_xyzw is None:
            raise ParameterError(
                describe(
                    "mounting rotation is to be estimated, not given",
                    field="mounting",
                    expected="a rotation",
                    found=repr(self.spec),
                    fix="use msdata.frames.estimate_mounting() on the drive's data",
                )
            )
        return Rotation.from_quat(np.asarray(self.quat_xyzw, dtype=np.float64))


@dataclass(frozen=True)
class ClockSpec:
    """How one stream's clock maps onto the vehicle IMU timeline (``docs/session.md`` §1.6).

    ``t_ref = τ + offset_s + drift_ppm·1e-6·(τ − τ₀)`` with τ the stream's time on the vehicle epoch
    and τ₀ its first sample. For ``"xcorr"`` the offset (and drift) are estimated
    (:func:`msdata.align.estimate_clock`) starting from ``initial`` + ``offset_s``.
    """

    method: Literal["shared", "known", "start", "xcorr"] = "shared"
    offset_s: float = 0.0
    drift_ppm: float = 0.0
    signal: Literal["auto", "yaw_rate", "acc", "a_y", "speed"] = "auto"
    initial: Literal["shared", "start"] = "shared"
    max_lag_s: float = 10.0
    drift: bool | None = None
    window_s: float = 60.0
    min_quality: float = 0.5


@dataclass(frozen=True)
class SensorSpec:
    """One ``[[sensors]]`` entry of the manifest."""

    id: str
    kind: SensorKind
    format: str | None = None
    stream: str | None = None
    options: Mapping[str, Any] = field(default_factory=dict)
    rate_hz: float | None = None
    reference_frame: str | None = None
    sensor_axes: str | None = None
    vector_frame: str | None = None
    mounting: Mounting = field(default_factory=Mounting)
    clock: ClockSpec = field(default_factory=ClockSpec)


@dataclass(frozen=True)
class SourceSpec:
    """A further source of a role's stream: another stream of the same file or another file, merged onto
    the first source's timeline by the load stage (:mod:`msdata.pipeline.sources`).

    Attributes
    ----------
    sensor, path, format, stream, options
        As for :class:`StreamSpec` (what :func:`msdata.load_stream` is called with).
    rate_hz, reference_frame, sensor_axes, vector_frame
        Its sensor's manifest overrides of the stream's metadata.
    clock
        How its clock maps onto the *first source's* timeline (default ``"shared"``: the same device or
        logger; ``"xcorr"`` estimates it against the first source).
    quantities
        What it provides (``"acc"``, ``"gyr"``, ``"orientation"``, extra names); empty: everything it has
        that no earlier source provides.
    """

    sensor: str
    path: Path
    format: str | None = None
    stream: str | None = None
    options: Mapping[str, Any] = field(default_factory=dict)
    rate_hz: float | None = None
    reference_frame: str | None = None
    sensor_axes: str | None = None
    vector_frame: str | None = None
    clock: ClockSpec = field(default_factory=ClockSpec)
    quantities: tuple[str, ...] = ()


@dataclass(frozen=True)
class StreamSpec:
    """One stream of one drive, with the sensor's settings merged with the drive's overrides.

    Attributes
    ----------
    kind
        ``"vehicle_imu"``, ``"head_orientation"`` or ``"head_acc"``.
    role
        ``"driver"`` / ``"passenger"`` for head streams, ``None`` for the vehicle IMU.
    sensor
        Sensor id.
    path
        Resolved absolute path of the file (or ROS2 bag folder).
    format, stream, options
        What :func:`msdata.load_stream` is called with.
    rate_hz, reference_frame, sensor_axes, vector_frame
        Manifest overrides of the stream's metadata (``None`` = keep the reader's).
    mounting, clock
        Mounting rotation and clock setting (of the role: the first source's sensor).
    quantities
        What the first source provides (empty: everything it has).
    sources
        Further sources merged onto the first one's timeline (a role given as a list of entries).
    """

    kind: SensorKind
    role: str | None
    sensor: str
    path: Path
    format: str | None = None
    stream: str | None = None
    options: Mapping[str, Any] = field(default_factory=dict)
    rate_hz: float | None = None
    reference_frame: str | None = None
    sensor_axes: str | None = None
    vector_frame: str | None = None
    mounting: Mounting = field(default_factory=Mounting)
    clock: ClockSpec = field(default_factory=ClockSpec)
    quantities: tuple[str, ...] = ()
    sources: tuple[SourceSpec, ...] = ()

    @property
    def label(self) -> str:
        """``"vehicle_imu"`` or e.g. ``"head_orientation[driver]"`` (used as a finding source)."""
        return stream_label(self.kind, self.role)

    @property
    def paths(self) -> tuple[Path, ...]:
        """The files (or bag folders) of every source, the first source's first."""
        return (self.path, *(s.path for s in self.sources if s.path != self.path))

    def source_label(self, index: int) -> str:
        """Label of source ``index`` (0 = the first): the stream label, then ``"<label>#2"``, ..."""
        return stream_label(self.kind, self.role, source=index)

    def first_source(self) -> SourceSpec:
        """The first source as a :class:`SourceSpec` (its clock is the role's, onto the vehicle)."""
        return SourceSpec(
            sensor=self.sensor,
            path=self.path,
            format=self.format,
            stream=self.stream,
            options=self.options,
            rate_hz=self.rate_hz,
            reference_frame=self.reference_frame,
            sensor_axes=self.sensor_axes,
            vector_frame=self.vector_frame,
            clock=self.clock,
            quantities=self.quantities,
        )

    def input_files(self) -> list[Path]:
        """Every file the readers of this stream's sources may read, sorted: the data files (a bag folder's
        files), their sidecar column maps ``<file>.columns.toml`` when there are some, and the
        ``options.columns`` files. What the results depend on, so what the cache keys and
        ``provenance.json`` hash."""
        from msdata.io.columns import sidecar_path

        files: set[Path] = set()
        for src in (self.first_source(), *self.sources):
            if src.path.is_dir():
                files.update(p for p in src.path.rglob("*") if p.is_file())
            else:
                files.add(src.path)
                side = sidecar_path(src.path)
                if side.is_file():
                    files.add(side)
            cmap = src.options.get("columns")
            if isinstance(cmap, str) and Path(cmap).is_file():
                files.add(Path(cmap))
        return sorted(files)


@dataclass(frozen=True)
class RunWindowSpec:
    """A run cut from the manifest: ``start_s`` ≤ t ≤ ``end_s``, s from the segmentation's time origin
    (the vehicle IMU timeline by default; s since 1970-01-01 UTC for ``origin = "utc"``)."""

    run: int
    start_s: float
    end_s: float
    label: str = ""


@dataclass(frozen=True)
class SegmentationSpec:
    """How the runs of a drive are cut (``"auto"``, ``"windows"`` or ``"whole"``).

    ``windows`` are seconds from ``origin`` (:data:`WINDOW_ORIGINS`); ``events`` is the event table they
    were read from (``start, end, label``), if any.
    """

    method: Literal["auto", "windows", "whole"] = "auto"
    windows: tuple[RunWindowSpec, ...] = ()
    threshold_m_s2: float = 0.5
    window_s: float = 4.0
    min_duration_s: float = 5.0
    min_speed_m_s: float = 2.0
    origin: Literal["timeline", "file_start", "vehicle_start", "utc"] = "timeline"
    events: Path | None = None


@dataclass(frozen=True)
class Participant:
    """One ``[[participants]]`` entry: an id and free metadata."""

    id: str
    metadata: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class DriveSpec:
    """One ``[[drives]]`` entry, resolved.

    Attributes
    ----------
    id, condition, runs, driver, passenger, notes
        As in the manifest (either ``driver`` or ``passenger`` may be ``None``, not both).
    vehicle_imu
        The vehicle IMU stream.
    head_orientation, head_acc
        Role (``"driver"`` / ``"passenger"``) → stream.
    vehicle_heads
        Roles whose head is declared rigid with the car (``head_orientation.<role> = "vehicle"``): their
        head frames come from the vehicle IMU alone.
    segmentation
        How runs are cut.
    stills
        Declared still periods ``(start_s, end_s)`` on the vehicle timeline (the car stopped, the
        occupants sitting still), used for mountings; empty: detected from the vehicle IMU.
    ratings
        The participants' MISC ratings of this drive (:class:`msdata.ratings.RatingsSpec`), or ``None``.
    after, gap_before_s
        For recordings without a wall clock: the drive recorded just before this one in the same
        exposure (same condition and occupants), and the time from its vehicle IMU's last sample to this
        drive's first, s (``None``: ordered by the vehicle clocks' epochs).
    """

    id: str
    condition: str
    runs: tuple[int, ...]
    driver: str | None
    passenger: str | None
    vehicle_imu: StreamSpec
    head_orientation: Mapping[str, StreamSpec] = field(default_factory=dict)
    head_acc: Mapping[str, StreamSpec] = field(default_factory=dict)
    vehicle_heads: tuple[str, ...] = ()
    segmentation: SegmentationSpec = field(default_factory=SegmentationSpec)
    stills: tuple[tuple[float, float], ...] = ()
    notes: str = ""
    ratings: RatingsSpec | None = None
    after: str | None = None
    gap_before_s: float | None = None

    @property
    def roles(self) -> tuple[str, ...]:
        """Roles present in this drive (those with a participant): ``("driver",)``, ``("passenger",)``
        or ``("driver", "passenger")``."""
        return tuple(r for r in ROLES if self.participant(r) is not None)

    def participant(self, role: str) -> str | None:
        """Participant id in ``role`` (``None`` when the drive has no passenger)."""
        if role == "driver":
            return self.driver
        if role == "passenger":
            return self.passenger
        raise ParameterError(
            describe("unknown role", field="role", expected="driver / passenger", found=repr(role))
        )

    def streams(self) -> list[StreamSpec]:
        """Every stream of the drive: the vehicle IMU first, then head orientation and head acc."""
        out = [self.vehicle_imu]
        out += [self.head_orientation[r] for r in ROLES if r in self.head_orientation]
        out += [self.head_acc[r] for r in ROLES if r in self.head_acc]
        return out


@dataclass(frozen=True)
class AnalysisDefaults:
    """The manifest's ``[analysis]`` table (defaults of :func:`msdata.metrics.analyse_drive`)."""

    rate_hz: float = 100.0
    max_gap_s: float = 0.1
    params: tuple[str, ...] = ("wada2018", "wada2018_driver")
    gia_source: Literal["vehicle", "head_acc"] = "vehicle"
    head_roll_rms: Literal["auto", "absolute", "demeaned"] = "auto"
    msi_quantity: str = "slalom_peak"
    xcorr_max_lag_s: float | Literal["quarter_period"] = XCORR_QUARTER_PERIOD
    heading_window_s: float = 30.0
    msi_rest_s: float = 1500.0
    misc_params: tuple[str, ...] | None = None
    fit_misc: bool = False
    fit_misc_by: Literal["participant", "role"] = "participant"
    fit_misc_free: tuple[str, ...] = ("b", "K", "beta1", "beta2")
    fit_misc_bounds: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    drive_start: Literal["recording", "first_still"] = "recording"
    slalom_taper_s: float = math.inf
    stats_unsound: Literal["exclude", "include"] = "exclude"
    role_pairing: Literal["participant", "drive"] = "participant"


@dataclass(frozen=True)
class Session:
    """A validated session manifest with resolved paths (picklable).

    Attributes
    ----------
    path
        Absolute path of ``session.toml``.
    root
        The session folder (paths in the manifest are relative to it).
    name, date, description, metadata
        The ``[session]`` table (``date`` as an ISO string or ``None``).
    analysis
        The ``[analysis]`` defaults.
    sensors, participants, drives
        id → spec, in manifest order.
    """

    path: Path
    root: Path
    name: str
    analysis: AnalysisDefaults
    sensors: Mapping[str, SensorSpec]
    participants: Mapping[str, Participant]
    drives: Mapping[str, DriveSpec]
    date: str | None = None
    description: str = ""
    metadata: Mapping[str, Any] = field(default_factory=dict)

    def drive(self, drive_id: str) -> DriveSpec:
        """The drive ``drive_id`` (a :class:`ParameterError` with a "did you mean" hint otherwise)."""
        try:
            return self.drives[drive_id]
        except KeyError:
            raise ParameterError(
                describe(
                    "unknown drive",
                    file=self.path,
                    field="drive",
                    expected="one of " + ", ".join(map(repr, self.drives)),
                    found=repr(drive_id) + _hint(drive_id, self.drives),
                )
            ) from None

    def input_files(self) -> list[Path]:
        """Every input file: the manifest first, then the data files sorted (bag folders expanded),
        with the column maps they use (``options.columns`` files and ``<file>.columns.toml`` sidecars)."""
        files: set[Path] = set()
        for d in self.drives.values():
            for s in d.streams():
                files.update(s.input_files())
            if d.segmentation.events is not None:
                files.add(d.segmentation.events)
            if d.ratings is not None:
                files.add(d.ratings.path)
        return [self.path, *sorted(files)]

    def input_folders(self) -> list[Path]:
        """The recordings that are folders (ROS 2 bags), sorted: msdata never writes inside one."""
        return sorted(
            {
                src.path
                for d in self.drives.values()
                for st in d.streams()
                for src in (st.first_source(), *st.sources)
                if src.path.is_dir()
            }
        )

    @property
    def has_ratings(self) -> bool:
        """True when any drive carries a ratings table."""
        return any(d.ratings is not None for d in self.drives.values())

    @property
    def head_roll_rms(self) -> Literal["absolute", "demeaned"]:
        """The RMS head roll the statistics use: ``[analysis] head_roll_rms``, with ``"auto"`` resolved
        (``"demeaned"`` when any head orientation mounting is ``"estimate"``, whose zero is the resting
        posture in the still periods, not a declared upright; ``"absolute"`` otherwise)."""
        if self.analysis.head_roll_rms != "auto":
            return self.analysis.head_roll_rms
        estimated = any(
            not s.mounting.zero_declared for d in self.drives.values() for s in d.head_orientation.values()
        )
        return "demeaned" if estimated else "absolute"

    def runs(self) -> list[tuple[str, str, int, str, str]]:
        """Every expected (drive, condition, run, role, participant) row of the metrics table."""
        out = []
        for d in self.drives.values():
            for run in d.runs:
                for role in d.roles:
                    out.append((d.id, d.condition, run, role, str(d.participant(role))))
        return out

    def to_dict(self) -> dict[str, Any]:
        """The resolved configuration as plain JSON-able data (for ``provenance.json``)."""
        import dataclasses

        def conv(o: Any) -> Any:
            if isinstance(o, Path):
                return str(o)
            if dataclasses.is_dataclass(o) and not isinstance(o, type):
                return {f.name: conv(getattr(o, f.name)) for f in dataclasses.fields(o)}
            if isinstance(o, Mapping):
                return {str(k): conv(v) for k, v in o.items()}
            if isinstance(o, list | tuple):
                return [conv(v) for v in o]
            return o

        out = conv(self)
        assert isinstance(out, dict)
        return out
