"""The session manifest ``session.toml``: parse, validate everything up front, resolve paths.

A session folder holds ``session.toml`` and the recordings. :func:`load_session` reads the manifest
with :mod:`tomllib`, checks **every** key, reference and file before any data file is opened, and
raises one :class:`msdata.errors.ManifestError` listing every problem (missing file, unknown sensor,
unknown participant, duplicate run, participant with no drives, bad rotation, unknown key with a
"did you mean" hint). The result is a :class:`Session`: plain frozen dataclasses (picklable) with
resolved absolute paths. The full format is documented in ``docs/session.md``.

Rotations given in the manifest (mountings) are ``vehicle_from_sensor`` for the vehicle IMU and
``head_from_sensor`` for head sensors, stored as scalar-last quaternions and returned as SciPy
``Rotation`` objects by :meth:`Mounting.rotation`.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import difflib
import itertools
import math
import os
import re
import tomllib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, Final, Literal

import numpy as np

from msdata.errors import ManifestError, MsdataError, ParameterError, describe
from msdata.ratings import RatingsSpec, read_ratings
from msdata.schema import STATISTIC_MSI, STATISTIC_MSI_ALIASES

if TYPE_CHECKING:
    from numpy.typing import NDArray
    from scipy.spatial.transform import Rotation

__all__ = [
    "CLOCK_METHODS",
    "CLOCK_SIGNALS",
    "FIT_MISC_BY",
    "HEAD_ROLL_RMS",
    "MSI_QUANTITIES",
    "ROLES",
    "SENSOR_KINDS",
    "WINDOW_ORIGINS",
    "XCORR_QUARTER_PERIOD",
    "AnalysisDefaults",
    "ClockSpec",
    "DriveSpec",
    "Mounting",
    "Participant",
    "RunWindowSpec",
    "SegmentationSpec",
    "SensorSpec",
    "Session",
    "SourceSpec",
    "StreamSpec",
    "load_session",
    "parse_manifest",
    "stream_label",
]

SENSOR_KINDS = ("vehicle_imu", "head_orientation", "head_acc")
ROLES = ("driver", "passenger")
CLOCK_METHODS = ("shared", "known", "start", "xcorr")
CLOCK_SIGNALS = ("auto", "yaw_rate", "acc", "a_y", "speed")
"""Signals that ``clock = { method = "xcorr", signal = ... }`` cross-correlates
(:func:`msdata.align.shared_signal`)."""
MANIFEST_NAME = "session.toml"
_NAME_RE = re.compile(r"^[A-Za-z0-9_.\-]+$")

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


def stream_label(kind: str, role: str | None, *, source: int = 0) -> str:
    """The label of a drive's stream: ``"vehicle_imu"`` or e.g. ``"head_orientation[driver]"``; with
    ``source`` ≥ 1, the label of the role's further source ``source + 1`` (a role from several sources).

    >>> stream_label("head_acc", "passenger"), stream_label("vehicle_imu", None, source=1)
    ('head_acc[passenger]', 'vehicle_imu#2')
    """
    label = kind if role is None else f"{kind}[{role}]"
    return label if source == 0 else f"{label}#{source + 1}"


# ====================================================================== the resolved objects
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
        return self.kind in ("estimate", "calibration")

    @property
    def zero_declared(self) -> bool:
        """True when the head-roll zero is known: a given rotation or a declared calibration posture
        (an ``"estimate"`` takes the resting posture in the still periods as upright)."""
        return self.kind != "estimate"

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


SOURCE_QUANTITIES = ("acc", "gyr", "orientation")
"""The motion quantities a source of a role can provide (any other name in ``quantities`` is an extra
channel, e.g. ``"speed"``)."""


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


WINDOW_ORIGINS = ("timeline", "file_start", "vehicle_start", "utc")
"""Time origins of manifest windows: the vehicle IMU timeline (``t = 0`` at its epoch, the default), the
first sample of the vehicle IMU file, the moment the vehicle starts moving (the end of its first still
period), or absolute UTC."""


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


# ====================================================================== validation machinery
def _hint(word: str, choices: Iterable[str]) -> str:
    close = difflib.get_close_matches(str(word), list(choices), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


class _Checker:
    """Collects problems; every check returns a usable value (or ``None``) and never raises."""

    def __init__(self, root: Path, check_files: bool) -> None:
        self.problems: list[str] = []
        self.root = root
        self.check_files = check_files
        self.roots = [root]  # where relative paths may lead: the session folder, [session] recordings

    def add(self, where: str, msg: str) -> None:
        self.problems.append(f"{where}: {msg}")

    def keys(self, table: Mapping[str, Any], where: str, allowed: Iterable[str]) -> None:
        allowed = list(allowed)
        for k in table:
            if k not in allowed:
                self.add(where, f"unknown key {k!r}{_hint(k, allowed)}; allowed keys: {', '.join(allowed)}")

    def get(
        self,
        table: Mapping[str, Any],
        key: str,
        where: str,
        kind: type | tuple[type, ...],
        *,
        required: bool = False,
        default: Any = None,
        what: str | None = None,
    ) -> Any:
        if key not in table:
            if required:
                self.add(where, f"missing required key {key!r} ({what or _type_name(kind)})")
            return default
        val = table[key]
        ok = isinstance(val, kind) and not (isinstance(val, bool) and bool not in _as_tuple(kind))
        if not ok:
            self.add(where, f"key {key!r}: expected {what or _type_name(kind)}, found {_show(val)}")
            return default
        if isinstance(val, float) and not math.isfinite(val):
            self.add(where, f"key {key!r}: expected a finite number, found {val!r}")
            return default
        return val

    def number(
        self,
        table: Mapping[str, Any],
        key: str,
        where: str,
        default: float | None,
        *,
        positive: bool = False,
        nonneg: bool = False,
        required: bool = False,
    ) -> float | None:
        val = self.get(table, key, where, (int, float), required=required, default=None, what="a number")
        if val is None:
            return default
        val = float(val)
        if positive and val <= 0:
            self.add(where, f"key {key!r}: expected a positive number, found {val!r}")
            return default
        if nonneg and val < 0:
            self.add(where, f"key {key!r}: expected a number ≥ 0, found {val!r}")
            return default
        return val

    def choice(
        self, table: Mapping[str, Any], key: str, where: str, choices: Iterable[str], default: Any
    ) -> Any:
        choices = list(choices)
        val = self.get(table, key, where, str, default=None, what="one of " + " / ".join(map(repr, choices)))
        if val is None:
            return default
        if val not in choices:
            self.add(
                where,
                f"key {key!r}: expected one of {' / '.join(map(repr, choices))}, found {val!r}"
                + _hint(val, choices),
            )
            return default
        return val

    def name(self, table: Mapping[str, Any], key: str, where: str) -> str | None:
        val = self.get(table, key, where, str, required=True, what="a non-empty string")
        if val is None:
            return None
        if not _NAME_RE.match(val):
            self.add(where, f"key {key!r}: expected letters, digits, '_', '-' or '.', found {val!r}")
            return None
        return str(val)

    def path(self, table: Mapping[str, Any], key: str, where: str) -> Path | None:
        val = self.get(table, key, where, str, required=True, what="a file path (string)")
        if val is None:
            return None
        if not val.strip():
            self.add(where, f"key {key!r}: empty file path")
            return None
        p = Path(val).expanduser()
        full = p if p.is_absolute() else self.root / p
        if not p.is_absolute() and not any(_lexically_inside(full, r) for r in self.roots):
            self.add(
                where,
                f"key {key!r}: {val!r} climbs out of the session folder (to {os.path.normpath(full)}): "
                "give an absolute path, or declare the folder the recordings live in with "
                "[session] recordings = '...'",
            )
            return None
        if self.check_files and full.is_symlink() and not full.exists():
            try:
                full.resolve(strict=True)
            except FileNotFoundError:
                self.add(where, f"key {key!r}: {val!r} is a broken symbolic link (to {full.readlink()})")
                return None
            except (RuntimeError, OSError):
                pass  # a loop: reported below
        try:
            full = full.resolve()
        except (RuntimeError, OSError) as err:  # RuntimeError: a symlink loop (Python < 3.13)
            self.add(where, f"key {key!r}: {val!r} is a symbolic link loop ({err})")
            return None
        if self.check_files:
            problem = _path_problem(full)
            if problem == "file not found":
                self.add(where, f"file not found: {val!r} (resolved to {full})")
                return full
            if problem:
                self.add(where, f"key {key!r}: {val!r} {problem} (resolved to {full})")
                return None
        return full


@dataclass
class _Known:
    """What the drive entries are checked against, filled section by section: the valid sensors, the ids
    of the invalid ones (reported already: no "unknown sensor" for them) and the participants."""

    sensors: dict[str, SensorSpec] = field(default_factory=dict)
    bad_sensors: set[str] = field(default_factory=set)
    participants: dict[str, Participant] = field(default_factory=dict)


_Identity = tuple[str, str, tuple[int, ...], dict[str, str | None]]
"""A drive's (id, condition, runs, role → participant), for the cross-drive checks."""


def _lexically_inside(path: Path, folder: Path) -> bool:
    """Whether ``path`` with its ``..`` resolved as text (symbolic links not followed) lies in ``folder``."""
    return Path(os.path.normpath(path)).is_relative_to(os.path.normpath(folder))


def _path_problem(full: Path) -> str | None:
    """Why a manifest path cannot be read (``None`` when it can): missing, a symbolic link loop or a
    broken link, not a regular file or folder, or unreadable (its first byte is read)."""
    import errno
    import stat

    try:
        st = full.stat()
    except FileNotFoundError:
        return "is a broken symbolic link" if full.is_symlink() else "file not found"
    except OSError as err:
        if err.errno == errno.ELOOP:
            return "is a symbolic link loop"
        return f"cannot be read ({err.strerror or err})"
    if stat.S_ISDIR(st.st_mode):
        try:
            next(full.iterdir(), None)
        except OSError as err:
            return f"is a folder that cannot be read ({err.strerror or err})"
        return None
    if not stat.S_ISREG(st.st_mode):
        return "is not a regular file (a device, pipe or socket)"
    try:
        with full.open("rb") as fh:
            fh.read(1)
    except OSError as err:
        return f"cannot be read ({err.strerror or err})"
    return None


def _as_tuple(kind: type | tuple[type, ...]) -> tuple[type, ...]:
    return kind if isinstance(kind, tuple) else (kind,)


def _type_name(kind: type | tuple[type, ...]) -> str:
    names = {
        str: "a string",
        int: "an integer",
        float: "a number",
        bool: "true/false",
        dict: "a table",
        list: "a list",
    }
    return " or ".join(names.get(k, k.__name__) for k in _as_tuple(kind))


def _show(val: Any) -> str:
    tname = {
        str: "string",
        int: "integer",
        float: "number",
        bool: "boolean",
        dict: "table",
        list: "list",
    }.get(type(val), type(val).__name__)
    text = repr(val)
    if len(text) > 60:
        text = text[:57] + "..."
    return f"{tname} {text}"


# ---------------------------------------------------------------------- mounting and clock parsing
def _parse_mounting(ck: _Checker, raw: Any, where: str) -> Mounting | None:
    """Parse a ``mounting`` value; ``None`` (and a problem) when invalid."""
    w = f"{where}, mounting"
    if isinstance(raw, str):
        return _mounting_word(ck, raw, w)
    if not isinstance(raw, dict):
        ck.add(w, f"expected a string or a table, found {_show(raw)}")
        return None
    if "calibration_s" in raw:
        return _parse_calibration(ck, raw, w)
    form = _mounting_form(ck, raw, w)
    if form is None:
        return None
    vals = raw[form]
    arr = _mounting_numbers(ck, vals, form, w)
    if arr is None:
        return None
    if form.startswith("quat"):
        return _mounting_quat(ck, raw, form, vals, arr, w)
    return _mounting_euler(ck, raw, vals, arr, w)


def _mounting_word(ck: _Checker, raw: str, w: str) -> Mounting | None:
    """``mounting = "identity"`` or ``"estimate"``."""
    if raw == "identity":
        return Mounting()
    if raw == "estimate":
        return Mounting(kind="estimate", quat_xyzw=None, spec="estimate")
    ck.add(
        w,
        f"expected 'identity', 'estimate' or a table with quat_wxyz / quat_xyzw / euler_deg, "
        f"found {raw!r}{_hint(raw, ['identity', 'estimate'])}",
    )
    return None


def _mounting_form(ck: _Checker, raw: Mapping[str, Any], w: str) -> str | None:
    """The one rotation form a mounting table gives (``quat_wxyz``, ``quat_xyzw`` or ``euler_deg``)."""
    forms = [k for k in ("quat_wxyz", "quat_xyzw", "euler_deg") if k in raw]
    ck.keys(raw, w, ["quat_wxyz", "quat_xyzw", "euler_deg", "sequence", "calibration_s"])
    if len(forms) != 1:
        ck.add(
            w,
            "give exactly one of quat_wxyz = [w, x, y, z], quat_xyzw = [x, y, z, w] or "
            f"euler_deg = [...] with sequence = '...'; found {forms or 'none'}",
        )
        return None
    return forms[0]


def _mounting_numbers(ck: _Checker, vals: Any, form: str, w: str) -> NDArray[np.float64] | None:
    """The components of a rotation form: a list of finite numbers."""
    if not isinstance(vals, list) or not all(
        isinstance(v, int | float) and not isinstance(v, bool) for v in vals
    ):
        ck.add(w, f"{form}: expected a list of numbers, found {_show(vals)}")
        return None
    arr = np.asarray(vals, dtype=np.float64)
    if not np.all(np.isfinite(arr)):
        ck.add(w, f"{form}: expected finite numbers, found {vals!r}")
        return None
    return arr


def _mounting_quat(
    ck: _Checker, raw: Mapping[str, Any], form: str, vals: list[Any], arr: NDArray[np.float64], w: str
) -> Mounting | None:
    """``quat_wxyz = [w, x, y, z]`` or ``quat_xyzw = [x, y, z, w]``: a unit quaternion (within 1 %)."""
    from scipy.spatial.transform import Rotation

    if "sequence" in raw:
        ck.add(w, "'sequence' only goes with euler_deg")
    if arr.size != 4:
        ck.add(w, f"{form}: expected 4 components, found {arr.size}")
        return None
    norm = float(np.linalg.norm(arr))
    if norm == 0.0 or abs(norm - 1.0) > 0.01:
        ck.add(w, f"{form}: expected a unit quaternion (norm within 1 % of 1), found norm {norm:.6g}")
        return None
    xyzw = arr[[1, 2, 3, 0]] if form == "quat_wxyz" else arr
    q = Rotation.from_quat(xyzw / norm).as_quat()
    return Mounting(kind="rotation", quat_xyzw=_quat_tuple(q), spec=f"{form} = {vals!r}")


def _mounting_euler(
    ck: _Checker, raw: Mapping[str, Any], vals: list[Any], arr: NDArray[np.float64], w: str
) -> Mounting | None:
    """``euler_deg = [...]`` with an explicit ``sequence`` (``"xyz"`` extrinsic, ``"ZYX"`` intrinsic)."""
    from scipy.spatial.transform import Rotation

    seq = raw.get("sequence")
    if not isinstance(seq, str):
        ck.add(
            w,
            "euler_deg needs an explicit sequence, e.g. sequence = 'xyz' (extrinsic) or 'ZYX' "
            f"(intrinsic); found {_show(seq) if seq is not None else 'none'}",
        )
        return None
    if not re.fullmatch(r"[xyz]{1,3}|[XYZ]{1,3}", seq):
        ck.add(w, f"sequence: expected 1-3 axes, all of 'xyz' or all of 'XYZ', found {seq!r}")
        return None
    if arr.size != len(seq):
        ck.add(w, f"euler_deg: sequence {seq!r} needs {len(seq)} angles, found {arr.size}")
        return None
    try:
        q = Rotation.from_euler(seq, arr, degrees=True).as_quat()
    except ValueError as err:
        ck.add(w, f"invalid Euler rotation: {err}")
        return None
    return Mounting(
        kind="rotation", quat_xyzw=_quat_tuple(q), spec=f"euler_deg = {vals!r}, sequence = {seq!r}"
    )


def _parse_calibration(ck: _Checker, raw: Mapping[str, Any], w: str) -> Mounting | None:
    """``mounting = { calibration_s = [start_s, end_s] }``: a declared calibration posture."""
    ck.keys(raw, w, ["calibration_s"])
    span = _parse_span(ck, raw["calibration_s"], f"{w}, calibration_s")
    if span is None:
        return None
    return Mounting(
        kind="calibration", quat_xyzw=None, spec=f"calibration_s = {list(span)!r}", calibration_s=span
    )


def _parse_span(ck: _Checker, raw: Any, where: str) -> tuple[float, float] | None:
    """``[start_s, end_s]`` (or a table ``{ start_s, end_s }``) with start < end, seconds."""
    if isinstance(raw, dict):
        ck.keys(raw, where, ["start_s", "end_s"])
        a = ck.number(raw, "start_s", where, None, required=True)
        b = ck.number(raw, "end_s", where, None, required=True)
    elif (
        isinstance(raw, list)
        and len(raw) == 2
        and all(isinstance(v, int | float) and not isinstance(v, bool) for v in raw)
    ):
        a, b = raw
    else:
        ck.add(where, f"expected [start_s, end_s] or {{ start_s, end_s }} in seconds, found {_show(raw)}")
        return None
    if a is None or b is None:
        return None
    if not (math.isfinite(float(a)) and math.isfinite(float(b))) or float(b) <= float(a):
        ck.add(where, f"expected finite start_s < end_s, found {a!r}, {b!r}")
        return None
    return (float(a), float(b))


def _quat_tuple(q: Any) -> tuple[float, float, float, float]:
    a = np.asarray(q, dtype=np.float64).reshape(4)
    return (float(a[0]), float(a[1]), float(a[2]), float(a[3]))


_CLOCK_KEYS = {
    "shared": ["method"],
    "known": ["method", "offset_s", "drift_ppm"],
    "start": ["method", "offset_s"],
    "xcorr": [
        "method",
        "signal",
        "initial",
        "initial_offset_s",
        "max_lag_s",
        "drift",
        "window_s",
        "min_quality",
    ],
}


def _parse_clock(ck: _Checker, raw: Any, where: str) -> ClockSpec | None:
    w = f"{where}, clock"
    if isinstance(raw, str):
        if raw in ("shared", "start", "xcorr"):
            return ClockSpec(method=raw)  # type: ignore[arg-type]
        ck.add(w, f"expected 'shared', 'start', 'xcorr' or a table, found {raw!r}{_hint(raw, CLOCK_METHODS)}")
        return None
    if not isinstance(raw, dict):
        ck.add(w, f"expected a string or a table, found {_show(raw)}")
        return None
    method = raw.get("method", "known" if ("offset_s" in raw or "drift_ppm" in raw) else None)
    if method not in CLOCK_METHODS:
        ck.add(
            w,
            f"key 'method': expected one of {' / '.join(map(repr, CLOCK_METHODS))}, found "
            f"{method!r}{_hint(str(method), CLOCK_METHODS)}",
        )
        return None
    ck.keys(raw, w, _CLOCK_KEYS[method])
    if method == "shared":
        return ClockSpec()
    if method == "known":
        off = ck.number(raw, "offset_s", w, 0.0)
        ppm = ck.number(raw, "drift_ppm", w, 0.0)
        return ClockSpec(method="known", offset_s=float(off or 0.0), drift_ppm=float(ppm or 0.0))
    if method == "start":
        return ClockSpec(method="start", offset_s=float(ck.number(raw, "offset_s", w, 0.0) or 0.0))
    drift_raw = raw.get("drift", "auto")
    drift: bool | None
    if drift_raw == "auto":
        drift = None
    elif isinstance(drift_raw, bool):
        drift = drift_raw
    else:
        ck.add(w, f"key 'drift': expected true, false or 'auto', found {_show(drift_raw)}")
        drift = None
    quality = ck.number(raw, "min_quality", w, 0.5)
    if quality is not None and not 0.0 <= quality <= 1.0:
        ck.add(w, f"key 'min_quality': expected a number in [0, 1], found {quality!r}")
        quality = 0.5
    return ClockSpec(
        method="xcorr",
        signal=ck.choice(raw, "signal", w, list(CLOCK_SIGNALS), "auto"),
        initial=ck.choice(raw, "initial", w, ["shared", "start"], "shared"),
        offset_s=float(ck.number(raw, "initial_offset_s", w, 0.0) or 0.0),
        max_lag_s=float(ck.number(raw, "max_lag_s", w, 10.0, positive=True) or 10.0),
        drift=drift,
        window_s=float(ck.number(raw, "window_s", w, 60.0, positive=True) or 60.0),
        min_quality=float(0.5 if quality is None else quality),
    )


# ---------------------------------------------------------------------- sections
_TOP_KEYS = ["schema", "session", "analysis", "sensors", "participants", "drives"]
_SESSION_KEYS = ["name", "date", "description", "metadata", "recordings"]
_ANALYSIS_KEYS = [
    "rate_hz",
    "max_gap_s",
    "params",
    "gia_source",
    "head_roll_rms",
    "msi_quantity",
    "xcorr_max_lag_s",
    "heading_window_s",
    "msi_rest_s",
    "misc_params",
    "fit_misc",
    "fit_misc_by",
    "fit_misc_free",
    "fit_misc_bounds",
    "drive_start",
    "slalom_taper_s",
    "stats_unsound",
    "role_pairing",
]
_SENSOR_KEYS = [
    "id",
    "kind",
    "format",
    "stream",
    "options",
    "rate_hz",
    "reference_frame",
    "sensor_axes",
    "vector_frame",
    "mounting",
    "clock",
]
_ENTRY_KEYS = ["sensor", "file", "stream", "format", "options", "mounting", "clock", "quantities"]
_DRIVE_KEYS = [
    "id",
    "condition",
    "runs",
    "run",
    "driver",
    "passenger",
    "notes",
    "vehicle_imu",
    "head_orientation",
    "head_acc",
    "segmentation",
    "still",
    "ratings",
    "after",
    "gap_before_s",
]
_SEG_KEYS = [
    "method",
    "windows",
    "events",
    "event_label",
    "origin",
    "threshold_m_s2",
    "window_s",
    "min_duration_s",
    "min_speed_m_s",
]


def _scalar_meta(ck: _Checker, table: Mapping[str, Any], where: str) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in table.items():
        if isinstance(v, _dt.date | _dt.datetime | _dt.time):
            out[k] = v.isoformat()
        elif isinstance(v, str | int | float | bool):
            out[k] = v
        else:
            ck.add(where, f"metadata key {k!r}: expected a string, number or boolean, found {_show(v)}")
    return out


def _parse_analysis(ck: _Checker, raw: Any) -> AnalysisDefaults:
    if raw is None:
        return AnalysisDefaults()
    w = "[analysis]"
    if not isinstance(raw, dict):
        ck.add(w, f"expected a table, found {_show(raw)}")
        return AnalysisDefaults()
    if "roll_remove_mean" in raw:
        ck.add(
            w,
            "key 'roll_remove_mean' was replaced by head_roll_rms = 'demeaned' | 'absolute' (both RMS "
            "values are always computed; head_roll_rms picks what the statistics use)",
        )
        raw = {k: v for k, v in raw.items() if k != "roll_remove_mean"}
    ck.keys(raw, w, _ANALYSIS_KEYS)
    d = AnalysisDefaults()
    params = ck.get(raw, "params", w, list, default=None, what="a list of parameter-set names")
    if params is not None and (not params or not all(isinstance(p, str) and p for p in params)):
        ck.add(w, f"key 'params': expected a non-empty list of strings, found {_show(params)}")
        params = None
    return AnalysisDefaults(
        rate_hz=float(ck.number(raw, "rate_hz", w, d.rate_hz, positive=True) or d.rate_hz),
        max_gap_s=float(ck.number(raw, "max_gap_s", w, d.max_gap_s, nonneg=True) or d.max_gap_s),
        params=tuple(params) if params else d.params,
        gia_source=ck.choice(raw, "gia_source", w, ["vehicle", "head_acc"], d.gia_source),
        head_roll_rms=ck.choice(raw, "head_roll_rms", w, list(HEAD_ROLL_RMS), d.head_roll_rms),
        msi_quantity=STATISTIC_MSI_ALIASES.get(
            q := ck.choice(raw, "msi_quantity", w, list(MSI_QUANTITIES), d.msi_quantity), q
        ),
        xcorr_max_lag_s=_parse_xcorr_max_lag(ck, raw, w),
        heading_window_s=float(
            ck.number(raw, "heading_window_s", w, d.heading_window_s, positive=True) or d.heading_window_s
        ),
        msi_rest_s=float(_or(ck.number(raw, "msi_rest_s", w, d.msi_rest_s, nonneg=True), d.msi_rest_s)),
        **_parse_misc_analysis(ck, raw, w),
        **_parse_exposure_analysis(ck, raw, w),
    )


def _parse_exposure_analysis(ck: _Checker, raw: Mapping[str, Any], w: str) -> dict[str, Any]:
    """The exposure and statistics keys of ``[analysis]``: ``drive_start``, ``slalom_taper_s``,
    ``stats_unsound``, ``role_pairing``."""
    d = AnalysisDefaults()
    taper: Any = raw.get("slalom_taper_s")
    if taper == "hann":
        taper = math.inf
    elif taper is not None:
        taper = ck.number(raw, "slalom_taper_s", w, d.slalom_taper_s, nonneg=True)
    return {
        "drive_start": ck.choice(raw, "drive_start", w, ["recording", "first_still"], d.drive_start),
        "slalom_taper_s": float(_or(taper, d.slalom_taper_s)),
        "stats_unsound": ck.choice(raw, "stats_unsound", w, ["exclude", "include"], d.stats_unsound),
        "role_pairing": ck.choice(raw, "role_pairing", w, ["participant", "drive"], d.role_pairing),
    }


def _parse_xcorr_max_lag(ck: _Checker, raw: Mapping[str, Any], w: str) -> float | Literal["quarter_period"]:
    """``xcorr_max_lag_s``: ``"quarter_period"`` (the default) or a positive finite number of seconds."""
    val = raw.get("xcorr_max_lag_s", XCORR_QUARTER_PERIOD)
    if val == XCORR_QUARTER_PERIOD:
        return XCORR_QUARTER_PERIOD
    number = isinstance(val, int | float) and not isinstance(val, bool)
    if number and math.isfinite(val) and val > 0:
        return float(val)
    hint = _hint(val, [XCORR_QUARTER_PERIOD]) if isinstance(val, str) else ""
    ck.add(
        w,
        f"key 'xcorr_max_lag_s': expected {XCORR_QUARTER_PERIOD!r} or a positive number of seconds, "
        f"found {_show(val)}{hint}",
    )
    return XCORR_QUARTER_PERIOD


def _names_list(ck: _Checker, raw: Mapping[str, Any], key: str, where: str) -> tuple[str, ...] | None:
    val = ck.get(raw, key, where, list, default=None, what="a list of names")
    if val is not None and (not val or not all(isinstance(p, str) and p for p in val)):
        ck.add(where, f"key {key!r}: expected a non-empty list of strings, found {_show(val)}")
        return None
    return None if val is None else tuple(val)


def _parse_misc_analysis(ck: _Checker, raw: Mapping[str, Any], w: str) -> dict[str, Any]:
    """The MISC keys of ``[analysis]``: ``misc_params``, ``fit_misc``, ``fit_misc_by``, ``fit_misc_free``,
    ``fit_misc_bounds`` (names of parameter sets and fields are checked when the analysis starts)."""
    d = AnalysisDefaults()
    out: dict[str, Any] = {
        "misc_params": _names_list(ck, raw, "misc_params", w),
        "fit_misc": bool(ck.get(raw, "fit_misc", w, bool, default=False)),
        "fit_misc_by": ck.choice(raw, "fit_misc_by", w, list(FIT_MISC_BY), d.fit_misc_by),
        "fit_misc_free": _names_list(ck, raw, "fit_misc_free", w) or d.fit_misc_free,
    }
    bounds = ck.get(raw, "fit_misc_bounds", w, dict, default={}, what="a table name = [lower, upper]")
    parsed: dict[str, tuple[float, float]] = {}
    for name, pair in bounds.items():
        ok = (
            isinstance(pair, list)
            and len(pair) == 2
            and all(isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) for v in pair)
            and pair[0] < pair[1]
        )
        if not ok:
            ck.add(
                w, f"fit_misc_bounds.{name}: expected [lower, upper] with lower < upper, found {_show(pair)}"
            )
            continue
        parsed[str(name)] = (float(pair[0]), float(pair[1]))
    out["fit_misc_bounds"] = parsed
    return out


def _or(value: float | None, default: float) -> float:
    return default if value is None else value


def _parse_sensor(ck: _Checker, raw: Any, i: int) -> SensorSpec | None:
    w = f"sensors[{i}]"
    if not isinstance(raw, dict):
        ck.add(w, f"expected a table, found {_show(raw)}")
        return None
    sid = ck.name(raw, "id", w)
    if sid:
        w = f"sensor {sid!r}"
    ck.keys(raw, w, _SENSOR_KEYS)
    kind = ck.get(raw, "kind", w, str, required=True, what="one of " + " / ".join(SENSOR_KINDS))
    if kind is not None and kind not in SENSOR_KINDS:
        ck.add(
            w,
            f"key 'kind': expected one of {' / '.join(SENSOR_KINDS)}, found {kind!r}"
            + _hint(kind, SENSOR_KINDS),
        )
        kind = None
    options = ck.get(raw, "options", w, dict, default={}, what="a table of reader options")
    mounting = _parse_mounting(ck, raw["mounting"], w) if "mounting" in raw else Mounting()
    clock = _parse_clock(ck, raw["clock"], w) if "clock" in raw else ClockSpec()
    if kind == "vehicle_imu" and clock is not None and clock.method != "shared":
        ck.add(
            f"{w}, clock",
            f"the vehicle IMU's clock is the reference timeline: expected 'shared', found {clock.method!r}",
        )
    ref = ck.choice(raw, "reference_frame", w, ["ENU", "NWU", "NED", "ZUP"], None)
    axes = ck.choice(raw, "sensor_axes", w, ["FLU", "FRD"], None)
    vframe = ck.choice(raw, "vector_frame", w, ["sensor", "earth"], None)
    rate = ck.number(raw, "rate_hz", w, None, positive=True)
    fmt = _check_format(ck, raw, w)
    if fmt:
        _check_options(ck, options, fmt, w)
    if sid is None or kind is None or mounting is None or clock is None or fmt is False:
        return None
    return SensorSpec(
        id=sid,
        kind=kind,
        format=fmt,
        stream=ck.get(raw, "stream", w, str),
        options=dict(options),
        rate_hz=rate,
        reference_frame=ref,
        sensor_axes=axes,
        vector_frame=vframe,
        mounting=mounting,
        clock=clock,
    )


def _parse_quantities(ck: _Checker, raw: Mapping[str, Any], where: str) -> tuple[str, ...]:
    """``quantities = ["acc", "gyr", "orientation", "speed", ...]``: what a source provides."""
    val = ck.get(raw, "quantities", where, list, default=[], what="a list of quantity names")
    if not all(isinstance(v, str) and v for v in val):
        ck.add(
            where, f"key 'quantities': expected names such as 'acc', 'gyr', 'orientation', found {_show(val)}"
        )
        return ()
    if "quantities" in raw and not val:
        ck.add(where, "key 'quantities': an empty list takes nothing from this source")
    return tuple(val)


def _parse_role(
    ck: _Checker, raw: Any, where: str, *, kind: SensorKind, role: str | None, known: _Known
) -> StreamSpec | None:
    """A role's stream entry: one table, or a list of tables (several sources merged onto the first)."""
    if not isinstance(raw, list):
        return _parse_entry(ck, raw, where, kind=kind, role=role, known=known)
    if not raw:
        ck.add(where, "expected at least one source { sensor = ..., file = ... }, found an empty list")
        return None
    first = _parse_entry(ck, raw[0], f"{where}[0]", kind=kind, role=role, known=known, multi=True)
    sources = []
    for i, item in enumerate(raw[1:], start=1):
        w = f"{where}[{i}]"
        spec = _parse_entry(ck, item, w, kind=kind, role=role, known=known, source=i, multi=True)
        if spec is None:
            continue
        if isinstance(item, dict) and "mounting" in item:
            ck.add(
                w,
                "a further source takes the mounting of the first source (all sources of a role share its "
                "axes): give 'mounting' in the first entry",
            )
        has_clock = isinstance(item, dict) and "clock" in item
        sources.append(
            SourceSpec(
                sensor=spec.sensor,
                path=spec.path,
                format=spec.format,
                stream=spec.stream,
                options=spec.options,
                rate_hz=spec.rate_hz,
                reference_frame=spec.reference_frame,
                sensor_axes=spec.sensor_axes,
                vector_frame=spec.vector_frame,
                clock=spec.clock if has_clock else ClockSpec(),
                quantities=spec.quantities,
            )
        )
    if first is None or len(sources) != len(raw) - 1:
        return None
    return dataclasses.replace(first, sources=tuple(sources))


def _parse_entry(
    ck: _Checker,
    raw: Any,
    where: str,
    *,
    kind: SensorKind,
    role: str | None,
    known: _Known,
    source: int = 0,
    multi: bool = False,
) -> StreamSpec | None:
    """One stream entry ``{ sensor = ..., file = ..., ... }``: the sensor's settings with the entry's
    overrides; ``None`` (and the problems) when invalid."""
    if not isinstance(raw, dict):
        ck.add(where, f"expected a table with 'sensor' and 'file', found {_show(raw)}")
        return None
    ck.keys(raw, where, _ENTRY_KEYS)
    sid = ck.get(raw, "sensor", where, str, required=True, what="a sensor id")
    path = ck.path(raw, "file", where)
    sensor = _entry_sensor(ck, sid, where, kind, known)
    options = ck.get(raw, "options", where, dict, default={}, what="a table of reader options")
    mounting = _parse_mounting(ck, raw["mounting"], where) if "mounting" in raw else None
    clock = _entry_clock(ck, raw, where, kind=kind, source=source, multi=multi)
    quantities = _parse_quantities(ck, raw, where)
    fmt = _check_format(ck, raw, where)
    if fmt:
        _check_options(ck, options, fmt, where)
    stream = ck.get(raw, "stream", where, str)
    merged = _entry_options(ck, sensor, options, where)
    if (
        sensor is None
        or path is None
        or fmt is False
        or ("mounting" in raw and mounting is None)
        or ("clock" in raw and clock is None)
    ):
        return None
    fmt = fmt if fmt is not None else sensor.format
    if ck.check_files:
        _check_input(ck, where, path, fmt, merged, sensor_options=set(sensor.options))
    return StreamSpec(
        kind=kind,
        role=role,
        sensor=sensor.id,
        path=path,
        format=fmt,
        stream=stream if stream is not None else sensor.stream,
        options=merged,
        rate_hz=sensor.rate_hz,
        reference_frame=sensor.reference_frame,
        sensor_axes=sensor.sensor_axes,
        vector_frame=sensor.vector_frame,
        mounting=mounting if mounting is not None else sensor.mounting,
        clock=clock if clock is not None else sensor.clock,
        quantities=quantities,
    )


def _entry_sensor(
    ck: _Checker, sid: str | None, where: str, kind: SensorKind, known: _Known
) -> SensorSpec | None:
    """The sensor an entry names, when it is known and of the entry's kind (an invalid sensor was
    reported already: no "unknown sensor" for it)."""
    if sid is None:
        return None
    if sid not in known.sensors:
        if sid not in known.bad_sensors:
            ck.add(
                where,
                f"unknown sensor {sid!r}{_hint(sid, known.sensors)}; known sensors: "
                f"{', '.join(known.sensors) or 'none'}",
            )
        return None
    sensor = known.sensors[sid]
    if sensor.kind != kind:
        ck.add(where, f"sensor {sid!r} is a {sensor.kind!r}, expected a {kind!r} sensor here")
        return None
    return sensor


def _entry_clock(
    ck: _Checker, raw: Mapping[str, Any], where: str, *, kind: SensorKind, source: int, multi: bool
) -> ClockSpec | None:
    """An entry's ``clock`` override (``None`` when absent or invalid); the vehicle IMU's first source
    is the reference timeline, its clock only ``"shared"``."""
    clock = _parse_clock(ck, raw["clock"], where) if "clock" in raw else None
    if kind == "vehicle_imu" and clock is not None and clock.method != "shared" and source == 0:
        ck.add(
            f"{where}, clock",
            f"the vehicle IMU's clock is the reference timeline: expected 'shared', found {clock.method!r}"
            + (" (a further source's clock maps it onto the first source)" if multi else ""),
        )
    return clock


def _entry_options(
    ck: _Checker, sensor: SensorSpec | None, options: Mapping[str, Any], where: str
) -> dict[str, Any]:
    """The sensor's reader options with the entry's over them; a ``columns`` map file resolved as a path
    relative to the manifest folder, like the data files."""
    merged = {**(sensor.options if sensor is not None else {}), **options}
    if isinstance(merged.get("columns"), str):
        reported = len(ck.problems)
        cpath = ck.path(merged, "columns", f"{where}, options")
        if cpath is not None and ck.check_files and cpath.is_dir():
            ck.add(
                f"{where}, options",
                f"key 'columns': {merged['columns']!r} is a folder, expected a column-map TOML file",
            )
        # a path with a problem (reported once, here) is not read again by the column-map check
        merged["columns"] = str(cpath) if cpath is not None and len(ck.problems) == reported else None
    return merged


def _check_format(ck: _Checker, raw: Mapping[str, Any], where: str) -> str | Literal[False] | None:
    """The ``format`` of a sensor or an entry: ``None`` when absent (sniffed from the content), ``False``
    (and a problem with a "did you mean") when it names no reader."""
    from msdata.io import format_names

    fmt = ck.get(raw, "format", where, str)
    if fmt is None:
        return None if "format" not in raw else False
    names = format_names()
    if fmt.lower() not in names:
        ck.add(
            where,
            f"key 'format': unknown format {fmt!r}{_hint(fmt.lower(), names)}; known formats: "
            + ", ".join(repr(n) for n in format_names(aliases=False)),
        )
        return False
    return str(fmt)


def _check_options(ck: _Checker, options: Mapping[str, Any], fmt: str, where: str) -> None:
    """Option names the reader of ``fmt`` does not accept (each with a "did you mean")."""
    from msdata.io import reader_options

    accepted = reader_options(fmt)
    for k in options:
        if k not in accepted:
            ck.add(
                f"{where}, options",
                f"option {k!r} is not accepted by the {fmt!r} reader{_hint(k, accepted)}; accepted: "
                + ", ".join(accepted),
            )


def _check_input(
    ck: _Checker,
    where: str,
    path: Path,
    fmt: str | None,
    options: Mapping[str, Any],
    sensor_options: set[str],
) -> None:
    """What can be checked of a data file without reading it: a folder only as a ROS2 bag, UTF-16 text,
    the reader's options when the format is sniffed, and the column map a CSV will be read with."""
    from msdata.io import RESAVE_UTF8, read_head, reader_options, sniff, utf16_text

    if not path.exists():
        return  # reported already
    if path.is_dir():
        if not (path / "metadata.yaml").is_file():
            ck.add(
                where,
                f"file {path.name!r} is a folder, expected a recording file (a folder is only valid as a "
                f"ROS2 bag holding metadata.yaml) (resolved to {path})",
            )
        return
    head = read_head(path)
    wide = utf16_text(head)
    if wide is not None:
        ck.add(where, f"file {path.name!r} is {wide}, which msdata does not read: {RESAVE_UTF8} ({path})")
        return
    if fmt is None:
        try:
            found = sniff(path, **options)
        except MsdataError:
            return
        if len(found) != 1:
            return  # the reader says why at run time
        fmt = found[0]
        accepted = reader_options(fmt)
        unknown = [k for k in options if k not in accepted]
        for k in unknown:
            side = "the sensor's" if k in sensor_options else "the"
            ck.add(
                f"{where}, options",
                f"{side} option {k!r} is not accepted by the {fmt!r} reader this file needs"
                f"{_hint(k, accepted)}; accepted: " + ", ".join(accepted),
            )
    if fmt.lower() in ("columns", "csv", "column", "intersense"):
        problem = _column_map_problem(path, options)
        if problem:
            ck.add(where, problem)


def _column_map_problem(path: Path, options: Mapping[str, Any]) -> str | None:
    """The error the column map a CSV would be read with gives (options, sidecar or preset), or ``None``."""
    from msdata.io.columns import parse_column_map, sidecar_path

    cmap = options.get("columns")
    preset = options.get("preset")
    try:
        if isinstance(cmap, str | Mapping):
            parse_column_map(cmap if isinstance(cmap, Mapping) else Path(cmap))
        elif sidecar_path(path).is_file() and preset is None:
            parse_column_map(sidecar_path(path))
        elif isinstance(preset, str):
            parse_column_map({"preset": preset}, str(path))
    except MsdataError as err:
        return f"column map: {err}"
    return None


def _parse_segmentation(ck: _Checker, raw: Any, where: str, runs: tuple[int, ...]) -> SegmentationSpec:
    w = f"{where}, segmentation"
    if raw is None:
        return SegmentationSpec()
    if not isinstance(raw, dict):
        ck.add(w, f"expected a table, found {_show(raw)}")
        return SegmentationSpec()
    ck.keys(raw, w, _SEG_KEYS)
    d = SegmentationSpec()
    given = "windows" in raw or "events" in raw
    method = ck.choice(raw, "method", w, ["auto", "windows", "whole"], "windows" if given else "auto")
    origin = ck.choice(raw, "origin", w, list(WINDOW_ORIGINS), "timeline")
    if "windows" in raw and "events" in raw:
        ck.add(w, "give either 'windows' or 'events' (an event table), not both")
    if method == "windows" and not given:
        ck.add(
            w,
            "method 'windows' needs windows = [{ run = n, start_s = a, end_s = b }, ...] or events = "
            "'events.csv' (start, end, label)",
        )
    if given and method != "windows":
        ck.add(w, f"windows or events given but method is {method!r}: use method = 'windows' or drop them")
    events = None
    before = len(ck.problems)
    if "events" in raw:
        events, table = _event_map(ck, raw, w, origin)
        windows = _read_events(ck, events, raw, w, runs, origin, table) if events is not None else []
    else:
        if "event_label" in raw:
            ck.add(w, "'event_label' selects rows of an event table: give events = 'file.csv'")
        windows = _parse_windows(ck, raw, w, runs, origin)
    if method == "windows" and given and not ("events" in raw and len(ck.problems) > before):
        _check_windows(ck, windows, w, runs)  # an event table's own problems say why runs lack windows
    if method == "whole" and len(runs) != 1:
        ck.add(w, f"method 'whole' makes one run, but the drive lists runs {list(runs)}")
    return SegmentationSpec(
        method=method,
        windows=tuple(windows),
        threshold_m_s2=float(
            ck.number(raw, "threshold_m_s2", w, d.threshold_m_s2, positive=True) or d.threshold_m_s2
        ),
        window_s=float(ck.number(raw, "window_s", w, d.window_s, positive=True) or d.window_s),
        min_duration_s=float(
            ck.number(raw, "min_duration_s", w, d.min_duration_s, positive=True) or d.min_duration_s
        ),
        min_speed_m_s=float(ck.number(raw, "min_speed_m_s", w, d.min_speed_m_s, nonneg=True) or 0.0),
        origin=origin,
        events=events,
    )


def _utc_seconds(val: Any) -> float | None:
    """Seconds since 1970-01-01 UTC of a TOML date-time or an ISO 8601 string (naive = UTC), else None."""
    if isinstance(val, str):
        try:
            val = _dt.datetime.fromisoformat(val.strip().replace("Z", "+00:00"))
        except ValueError:
            return None
    if not isinstance(val, _dt.datetime):
        return None
    if val.tzinfo is None:
        val = val.replace(tzinfo=_dt.UTC)
    return val.timestamp()


def _window_time(ck: _Checker, item: Mapping[str, Any], key: str, where: str, origin: str) -> float | None:
    """A window edge: ``start_s``/``end_s`` seconds from the origin, or (``origin = "utc"``) ``start``/``end``
    as TOML date-times or ISO strings."""
    if origin == "utc":
        if f"{key}_s" in item:
            ck.add(where, f"origin 'utc' takes {key} = <date-time> (e.g. 2024-05-03T10:15:00Z), not {key}_s")
            return None
        if key not in item:
            ck.add(where, f"missing required key {key!r} (a UTC date-time such as 2024-05-03T10:15:00Z)")
            return None
        sec = _utc_seconds(item[key])
        if sec is None:
            ck.add(where, f"key {key!r}: expected a UTC date-time, found {_show(item[key])}")
        return sec
    if key in item:
        ck.add(where, f"key {key!r} is a date-time edge for origin = 'utc'; give {key}_s (seconds) here")
        return None
    return ck.number(item, f"{key}_s", where, None, required=True)


def _parse_windows(
    ck: _Checker, raw: Mapping[str, Any], w: str, runs: tuple[int, ...], origin: str
) -> list[RunWindowSpec]:
    windows: list[RunWindowSpec] = []
    raw_w = ck.get(raw, "windows", w, list, default=None, what="a list of {run, start_s, end_s} tables")
    for j, item in enumerate(raw_w or []):
        ww = f"{w}, windows[{j}]"
        if not isinstance(item, dict):
            ck.add(ww, f"expected a table {{ run, start_s, end_s }}, found {_show(item)}")
            continue
        ck.keys(item, ww, ["run", "start_s", "end_s"] if origin != "utc" else ["run", "start", "end"])
        run = ck.get(item, "run", ww, int, required=True)
        a = _window_time(ck, item, "start", ww, origin)
        b = _window_time(ck, item, "end", ww, origin)
        if run is None or a is None or b is None:
            continue
        if b <= a:
            ck.add(ww, f"expected start < end, found {a!r}, {b!r}")
            continue
        if run not in runs:
            ck.add(ww, f"run {run} is not among this drive's runs {list(runs)}")
        windows.append(RunWindowSpec(int(run), float(a), float(b)))
    return windows


def _check_windows(ck: _Checker, windows: list[RunWindowSpec], w: str, runs: tuple[int, ...]) -> None:
    got = [x.run for x in windows]
    for r in runs:
        if got.count(r) == 0:
            ck.add(w, f"run {r} has no window")
        elif got.count(r) > 1:
            ck.add(w, f"run {r} has {got.count(r)} windows, expected one")
    ordered = sorted(windows, key=lambda x: x.start_s)
    for x, y in itertools.pairwise(ordered):
        if y.start_s < x.end_s:
            ck.add(w, f"windows of runs {x.run} and {y.run} overlap")


_EVENT_COLUMNS = {"start": ("start", "start_s"), "end": ("end", "end_s"), "label": ("label",)}
EVENT_UNITS: Mapping[str, float] = MappingProxyType({"s": 1.0, "ms": 1e-3, "min": 60.0})
"""Units of an event table's times (``events = { ..., unit = "ms" }``) → seconds."""
_EVENT_KEYS = ("file", "start", "end", "label", "unit", "offset_s")


@dataclass(frozen=True)
class _EventTable:
    """How to read an event table: its start / end / label column names (``None``: the default names of
    :data:`_EVENT_COLUMNS`), the unit of its times and the seconds added to each after the unit."""

    columns: Mapping[str, str | None]
    scale: float = 1.0
    offset_s: float = 0.0


def _event_map(ck: _Checker, raw: Mapping[str, Any], w: str, origin: str) -> tuple[Path | None, _EventTable]:
    """``events = "file.csv"`` or ``events = { file = ..., start = ..., end = ..., label = ..., unit = "s",
    offset_s = 0.0 }``: the table's path and how to read it."""
    spec = raw["events"]
    if not isinstance(spec, dict):
        return ck.path(raw, "events", w), _EventTable(dict.fromkeys(_EVENT_COLUMNS))
    where = f"{w}, events"
    ck.keys(spec, where, _EVENT_KEYS)
    names = {k: ck.get(spec, k, where, str, what="a column name") for k in _EVENT_COLUMNS}
    unit = ck.choice(spec, "unit", where, list(EVENT_UNITS), "s")
    offset = ck.number(spec, "offset_s", where, 0.0) or 0.0
    if origin == "utc" and ("unit" in spec or "offset_s" in spec):
        ck.add(
            where, "unit and offset_s apply to times in seconds; with origin = 'utc' the times are date-times"
        )
    return ck.path(spec, "file", where), _EventTable(names, EVENT_UNITS[unit], float(offset))


def _event_rows(
    ck: _Checker, path: Path, where: str, table: _EventTable
) -> tuple[list[dict[str, str]], dict[str, str]]:
    """The rows of an event table and its ``start`` / ``end`` / ``label`` column names (those ``table``
    names, else the defaults; ``[]`` and one problem per missing column when it cannot be read or lacks
    one)."""
    import csv

    try:
        with path.open(newline="", encoding="utf-8-sig") as fh:
            sample = fh.read(4096)
            fh.seek(0)
            dialect = csv.Sniffer().sniff(sample, delimiters=",;\t") if sample.strip() else csv.excel
            rows = list(csv.DictReader(fh, dialect=dialect))
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        ck.add(where, f"cannot read the event table: {err}")
        return [], {}
    header = {(k or "").strip().lower(): k for k in (rows[0].keys() if rows else [])}
    cols = {}
    for key, names in _EVENT_COLUMNS.items():
        given = table.columns.get(key)
        wanted = (given.strip().lower(),) if given else names
        found = next((header[n] for n in wanted if n in header), None)
        if found is None:
            expected = f"the column {given!r} (events.{key})" if given else f"a column {' or '.join(names)}"
            fix = "" if given else f"; name yours with events = {{ file = ..., {key} = '<column>' }}"
            ck.add(where, f"missing column {key!r}: expected {expected}; found {sorted(header)}{fix}")
        else:
            cols[key] = found
    return (rows, cols) if len(cols) == len(_EVENT_COLUMNS) else ([], {})


def _pick_events(
    ck: _Checker,
    rows: list[dict[str, str]],
    cols: dict[str, str],
    rx: re.Pattern[str] | None,
    origin: str,
    where: str,
    table: _EventTable,
) -> list[tuple[float, float, str, int]]:
    """(start, end, label, line) of the rows whose label matches ``rx``, in time order; times in
    seconds (``table``'s unit, plus its offset)."""
    picked: list[tuple[float, float, str, int]] = []
    for i, row in enumerate(rows, start=2):
        label = (row[cols["label"]] or "").strip()
        if rx is not None and not rx.search(label):
            continue
        edges = []
        for key in ("start", "end"):
            cell = (row[cols[key]] or "").strip()
            val = _utc_seconds(cell) if origin == "utc" else _float_or_none(cell)
            if val is not None and origin != "utc":
                val = val * table.scale + table.offset_s
            if val is None:
                what = "a UTC date-time" if origin == "utc" else f"seconds from the origin {origin!r}"
                ck.add(where, f"line {i}, column {cols[key]!r}: expected {what}, found {cell!r}")
            edges.append(val)
        if edges[0] is not None and edges[1] is not None:
            picked.append((edges[0], edges[1], label, i))
    return sorted(picked)


def _read_events(
    ck: _Checker,
    path: Path,
    raw: Mapping[str, Any],
    w: str,
    runs: tuple[int, ...],
    origin: str,
    table: _EventTable,
) -> list[RunWindowSpec]:
    """The run windows of an event table: a CSV with the columns ``start``, ``end`` (seconds from the
    origin, or date-times for ``origin = "utc"``) and ``label``. The rows whose label matches
    ``event_label`` (a regular expression, searched; default every row) are the runs; a row's run is the
    first integer in its label when every selected label has one, else the selected rows in time order
    are the drive's runs in order."""
    where = f"{w}, events {str(path)!r}"
    if not path.is_file():
        return []
    pattern = ck.get(raw, "event_label", w, str, default=None, what="a regular expression")
    try:
        rx = re.compile(pattern) if pattern else None
    except re.error as err:
        ck.add(w, f"key 'event_label': invalid regular expression {pattern!r} ({err})")
        return []
    rows, cols = _event_rows(ck, path, where, table)
    picked = _pick_events(ck, rows, cols, rx, origin, where, table) if cols else []
    if cols and not picked:
        ck.add(where, "no event row selected" + (f" by event_label {pattern!r}" if pattern else ""))
    if not picked:
        return []
    numbers = [re.search(r"\d+", p[2]) for p in picked]
    if all(numbers):
        nums = [int(m.group()) for m in numbers if m is not None]
    elif len(picked) == len(runs):
        nums = list(runs)
    else:
        ck.add(
            where,
            f"{len(picked)} event rows selected for the runs {list(runs)}: label them with their run number "
            "(e.g. 'run 2') or select exactly one row per run with event_label",
        )
        return []
    out = []
    for (a, b, label, line), run in zip(picked, nums, strict=True):
        if b <= a:
            ck.add(where, f"line {line}: expected start < end, found {a!r}, {b!r}")
        elif run not in runs:
            msg = f"line {line}: run {run} (label {label!r}) is not among this drive's runs {list(runs)}"
            ck.add(where, msg)
        else:
            out.append(RunWindowSpec(run, float(a), float(b), label))
    return out


def _float_or_none(text: str) -> float | None:
    try:
        v = float(text)
    except ValueError:
        return None
    return v if math.isfinite(v) else None


def _parse_drive(
    ck: _Checker, raw: Any, i: int, known: _Known, identities: list[_Identity]
) -> DriveSpec | None:
    """One ``[[drives]]`` entry; its identity (id, condition, runs, people) goes to ``identities`` for the
    cross-drive checks even when a stream of it is invalid."""
    w = f"drives[{i}]"
    if not isinstance(raw, dict):
        ck.add(w, f"expected a table, found {_show(raw)}")
        return None
    did = ck.name(raw, "id", w)
    if did:
        w = f"drive {did!r}"
    ck.keys(raw, w, _DRIVE_KEYS)
    condition = _drive_condition(ck, raw, w)
    runs = _drive_runs(ck, raw, w)
    people = _drive_people(ck, raw, w, known.participants)
    notes = ck.get(raw, "notes", w, str, default="")
    vehicle = _drive_vehicle(ck, raw, w, known)
    heads, rigid = _drive_heads(ck, raw, w, known)
    seg = _parse_segmentation(ck, raw.get("segmentation"), w, runs or ())
    stills = _parse_stills(ck, raw.get("still"), f"{w}, still")
    ratings = _parse_ratings(ck, raw.get("ratings"), f"{w}, ratings", known.participants, people)
    after, gap = _drive_after(ck, raw, w)
    if did is not None and condition is not None and runs is not None:
        identities.append((did, condition, runs, people))
    if did is None or condition is None or runs is None or vehicle is None:
        return None
    if people["driver"] is None and people["passenger"] is None:
        return None
    return DriveSpec(
        id=did,
        condition=condition,
        runs=runs,
        driver=people["driver"],
        passenger=people["passenger"],
        vehicle_imu=vehicle,
        head_orientation=heads["head_orientation"],
        head_acc=heads["head_acc"],
        vehicle_heads=tuple(r for r in ROLES if r in rigid),
        segmentation=seg,
        stills=stills,
        notes=str(notes),
        ratings=ratings,
        after=after,
        gap_before_s=gap,
    )


def _drive_after(ck: _Checker, raw: Mapping[str, Any], w: str) -> tuple[str | None, float | None]:
    """``after`` (a drive id) and ``gap_before_s`` (≥ 0 s): given together or not at all."""
    after = ck.get(raw, "after", w, str, default=None, what="the id of the drive recorded just before")
    gap = ck.number(raw, "gap_before_s", w, None, nonneg=True)
    if (after is None) != (gap is None):
        ck.add(
            w, "keys 'after' and 'gap_before_s' go together: the drive before this one and the time between"
        )
        return None, None
    return after, None if gap is None else float(gap)


def _check_one_recording_per_role(ck: _Checker, drives: Mapping[str, DriveSpec]) -> None:
    """The driver's and the passenger's head sensors of a drive are different recordings: the same file
    and stream for both roles is a copy-paste error that would give two people identical head data."""
    for did, d in drives.items():
        for kind, table in (("head_orientation", d.head_orientation), ("head_acc", d.head_acc)):
            a, b = table.get("driver"), table.get("passenger")
            if a is None or b is None:
                continue
            if (a.path.resolve(), a.stream) == (b.path.resolve(), b.stream):
                where = f" (stream {a.stream!r})" if a.stream else ""
                ck.add(
                    f"drive {did!r}",
                    f"{kind}.driver and {kind}.passenger are the same recording ({a.path.name}{where}): "
                    "each occupant needs their own sensor's file or stream",
                )


def _check_after(ck: _Checker, drives: Mapping[str, DriveSpec]) -> None:
    """Every ``after`` names another drive of the same condition and occupants, without a loop."""
    for did, d in drives.items():
        if d.after is None:
            continue
        prev = drives.get(d.after)
        w = f"drive {did!r}"
        if prev is None or prev.id == did:
            ck.add(
                w,
                f"key 'after': {d.after!r} is not another drive of the session"
                + _hint(d.after, list(drives)),
            )
        elif (prev.condition, prev.driver, prev.passenger) != (d.condition, d.driver, d.passenger):
            ck.add(
                w,
                f"key 'after': drive {d.after!r} has condition {prev.condition!r}, driver {prev.driver!r}, "
                f"passenger {prev.passenger!r}; this one {d.condition!r}, {d.driver!r}, {d.passenger!r} "
                "(an exposure chains the recordings of the same people in the same condition)",
            )
    for did in drives:
        seen, cur = {did}, drives[did].after
        while cur is not None and cur in drives:
            if cur in seen:
                ck.add(f"drive {did!r}", "key 'after': the drives' 'after' keys form a loop")
                break
            seen.add(cur)
            cur = drives[cur].after


def _drive_condition(ck: _Checker, raw: Mapping[str, Any], w: str) -> str | None:
    """The drive's ``condition`` (a non-empty string)."""
    condition = ck.get(raw, "condition", w, str, required=True, what="a condition name such as 'mild'")
    if isinstance(condition, str) and not condition.strip():
        ck.add(w, "key 'condition': empty string")
        return None
    return condition


def _drive_runs(ck: _Checker, raw: Mapping[str, Any], w: str) -> tuple[int, ...] | None:
    """The run numbers: ``runs = [1, 2, 3]`` (checked: distinct, ≥ 0) or ``run = n``."""
    if "runs" in raw and "run" in raw:
        ck.add(w, "give either 'runs' (a list) or 'run' (one number), not both")
        return None
    if "run" in raw:
        val = ck.get(raw, "run", w, int)
        return None if val is None else (int(val),)
    if "runs" not in raw:
        ck.add(w, "missing required key 'runs' (the run numbers recorded in this drive, e.g. [1, 2, 3])")
        return None
    val = raw["runs"]
    if not (
        isinstance(val, list) and val and all(isinstance(v, int) and not isinstance(v, bool) for v in val)
    ):
        ck.add(w, f"key 'runs': expected a non-empty list of integers, found {_show(val)}")
        return None
    runs = tuple(int(v) for v in val)
    dups = sorted({v for v in runs if runs.count(v) > 1})
    if dups:
        ck.add(w, f"duplicate run number(s) {dups} in 'runs'")
    if any(v < 0 for v in runs):
        ck.add(w, f"run numbers must be ≥ 0, found {list(runs)}")
    return runs


def _drive_people(
    ck: _Checker, raw: Mapping[str, Any], w: str, participants: Mapping[str, Participant]
) -> dict[str, str | None]:
    """Role → participant id (``None`` for a role the drive has not); at least one, two different."""
    people: dict[str, str | None] = {}
    for role in ROLES:
        pid = ck.get(raw, role, w, str, what="a participant id")
        if pid is not None and pid not in participants:
            ck.add(w, f"{role}: unknown participant {pid!r}{_hint(pid, participants)}")
        people[role] = pid
    if not any(r in raw for r in ROLES):
        ck.add(w, "missing key 'driver' or 'passenger' (a drive needs at least one participant)")
    if people["driver"] is not None and people["driver"] == people["passenger"]:
        ck.add(w, f"driver and passenger are the same participant {people['driver']!r}")
    return people


def _drive_vehicle(ck: _Checker, raw: Mapping[str, Any], w: str, known: _Known) -> StreamSpec | None:
    """The required vehicle IMU stream."""
    if "vehicle_imu" not in raw:
        ck.add(w, "missing required table [drives.vehicle_imu] (sensor = ..., file = ...)")
        return None
    return _parse_role(
        ck, raw["vehicle_imu"], f"{w}, vehicle_imu", kind="vehicle_imu", role=None, known=known
    )


def _drive_heads(
    ck: _Checker, raw: Mapping[str, Any], w: str, known: _Known
) -> tuple[dict[str, dict[str, StreamSpec]], list[str]]:
    """The head streams (kind → role → stream) and the roles whose head is rigid with the car
    (``head_orientation.<role> = "vehicle"``), which take no head accelerometer."""
    heads: dict[str, dict[str, StreamSpec]] = {"head_orientation": {}, "head_acc": {}}
    rigid: list[str] = []
    kind: SensorKind
    for kind in ("head_orientation", "head_acc"):
        if kind in raw:
            _drive_head_table(ck, raw, w, kind, known, heads[kind], rigid)
    for role in rigid:
        if role in heads["head_acc"]:
            ck.add(
                f"{w}, head_acc.{role}",
                f"the {role}'s head is declared rigid with the vehicle (head_orientation.{role} = "
                "'vehicle'): its specific force is the vehicle's; drop the head accelerometer",
            )
    return heads, rigid


def _drive_head_table(
    ck: _Checker,
    raw: Mapping[str, Any],
    w: str,
    kind: SensorKind,
    known: _Known,
    out: dict[str, StreamSpec],
    rigid: list[str],
) -> None:
    """The ``head_orientation`` or ``head_acc`` table: a stream per role into ``out``; a
    ``head_orientation`` role given as ``"vehicle"`` into ``rigid``."""
    tab = raw[kind]
    if not isinstance(tab, dict):
        ck.add(f"{w}, {kind}", f"expected a table with 'driver' and/or 'passenger', found {_show(tab)}")
        return
    ck.keys(tab, f"{w}, {kind}", ROLES)
    for role in ROLES:
        if role not in tab:
            continue
        where = f"{w}, {kind}.{role}"
        if role not in raw:
            ck.add(where, f"a {role} stream is given but the drive has no {role!r}")
        if tab[role] == "vehicle" and kind == "head_orientation":
            rigid.append(role)
            continue
        if isinstance(tab[role], str):
            ck.add(
                where,
                "expected a stream entry { sensor = ..., file = ... }"
                + (" or 'vehicle' (a head rigid with the car)" if kind == "head_orientation" else "")
                + f", found {tab[role]!r}",
            )
            continue
        spec = _parse_role(ck, tab[role], where, kind=kind, role=role, known=known)
        if spec is not None:
            out[role] = spec


def _parse_ratings(
    ck: _Checker,
    raw: Any,
    where: str,
    participants: Mapping[str, Participant],
    people: Mapping[str, str | None],
) -> RatingsSpec | None:
    """``ratings = "file.csv"`` or ``ratings = { file = "file.csv" }``: the drive's MISC ratings, read and
    validated now (msdata.ratings), every problem naming the file and line."""
    if raw is None:
        return None
    if isinstance(raw, str):
        path = ck.path({"ratings": raw}, "ratings", where)
    elif isinstance(raw, dict):
        ck.keys(raw, where, ["file"])
        path = ck.path(raw, "file", where)
    else:
        ck.add(where, f"expected a file path or a table {{ file = '...' }}, found {_show(raw)}")
        return None
    if path is None or not ck.check_files or not path.is_file():
        return None
    shown = path.relative_to(ck.root) if path.is_relative_to(ck.root) else path
    spec, problems = read_ratings(
        path, known=participants, people=[p for p in people.values() if p], name=str(shown)
    )
    for msg in problems:
        ck.add(where, msg)
    return spec


def _parse_stills(ck: _Checker, raw: Any, where: str) -> tuple[tuple[float, float], ...]:
    """``still = { start_s, end_s }`` or a list of them (or of ``[start_s, end_s]`` pairs)."""
    if raw is None:
        return ()
    items = raw if isinstance(raw, list) and raw and not isinstance(raw[0], int | float) else [raw]
    out = [
        _parse_span(ck, item, f"{where}[{i}]" if len(items) > 1 else where) for i, item in enumerate(items)
    ]
    return tuple(sorted(x for x in out if x is not None))


# ---------------------------------------------------------------------- the top level and cross-drive checks
@dataclass(frozen=True)
class _SessionTable:
    """The ``[session]`` table as parsed (``name`` ``None`` when missing or invalid)."""

    name: str | None = None
    date: str | None = None
    description: str = ""
    metadata: dict[str, Any] = field(default_factory=dict)


def _parse_session_table(ck: _Checker, sess: Any) -> _SessionTable:
    """The required ``[session]`` table: ``name``, ``date``, ``description``, ``metadata``."""
    if sess is None:
        ck.add("top level", "missing required table [session] (with at least name = '...')")
        return _SessionTable()
    if not isinstance(sess, dict):
        ck.add("[session]", f"expected a table, found {_show(sess)}")
        return _SessionTable()
    ck.keys(sess, "[session]", _SESSION_KEYS)
    name = ck.name(sess, "name", "[session]")
    date = _session_date(ck, sess["date"]) if "date" in sess else None
    description = str(ck.get(sess, "description", "[session]", str, default=""))
    mt = ck.get(sess, "metadata", "[session]", dict, default={}, what="a table")
    rec = ck.get(sess, "recordings", "[session]", str, what="a folder path (string)")
    if isinstance(rec, str) and rec.strip():
        ck.roots.append(Path(os.path.normpath(ck.root / Path(rec).expanduser())))
    elif rec is not None:
        ck.add("[session]", "key 'recordings': empty folder path")
    return _SessionTable(name, date, description, _scalar_meta(ck, mt, "[session], metadata"))


def _session_date(ck: _Checker, dv: Any) -> str | None:
    """``date = 2018-06-12`` (a TOML date or a ``YYYY-MM-DD`` string) as an ISO string."""
    if isinstance(dv, _dt.date):
        return dv.isoformat()
    if not isinstance(dv, str):
        ck.add("[session]", f"key 'date': expected a date, found {_show(dv)}")
        return None
    try:
        return _dt.date.fromisoformat(dv).isoformat()
    except ValueError:
        ck.add("[session]", f"key 'date': expected YYYY-MM-DD, found {dv!r}")
        return None


def _array_of_tables(ck: _Checker, data: Mapping[str, Any], key: str) -> list[Any]:
    """The entries of a required, non-empty array of tables ``[[key]]`` (``[]`` when it is not a list)."""
    val = data.get(key)
    if val is None:
        ck.add("top level", f"missing [[{key}]] entries")
        return []
    if not isinstance(val, list):
        ck.add("top level", f"key {key!r}: expected an array of tables [[{key}]], found {_show(val)}")
        return []
    if not val:
        ck.add("top level", f"[[{key}]] is empty")
    return val


def _parse_sensors(ck: _Checker, entries: list[Any], known: _Known) -> None:
    """The ``[[sensors]]`` into ``known``: the valid ones by id, the ids of the invalid ones apart."""
    for i, raw in enumerate(entries):
        spec = _parse_sensor(ck, raw, i)
        sid = raw.get("id") if isinstance(raw, dict) else None
        if isinstance(sid, str) and (sid in known.sensors or sid in known.bad_sensors) and spec is not None:
            ck.add(f"sensors[{i}]", f"duplicate sensor id {sid!r}")
            continue
        if spec is None:
            if isinstance(sid, str):
                known.bad_sensors.add(sid)
            continue
        known.sensors[spec.id] = spec


def _parse_participants(ck: _Checker, entries: list[Any], known: _Known) -> None:
    """The ``[[participants]]`` into ``known``: an id each, the other keys as scalar metadata."""
    for i, raw in enumerate(entries):
        w = f"participants[{i}]"
        if not isinstance(raw, dict):
            ck.add(w, f"expected a table, found {_show(raw)}")
            continue
        pid = ck.name(raw, "id", w)
        if pid is None:
            continue
        if pid in known.participants:
            ck.add(w, f"duplicate participant id {pid!r}")
            continue
        known.participants[pid] = Participant(
            pid, _scalar_meta(ck, {k: v for k, v in raw.items() if k != "id"}, f"participant {pid!r}")
        )


def _parse_drives(
    ck: _Checker, entries: list[Any], known: _Known
) -> tuple[dict[str, DriveSpec], list[_Identity]]:
    """The ``[[drives]]`` by id, and the identity of every drive that has one (for the cross-drive
    checks)."""
    drives: dict[str, DriveSpec] = {}
    identities: list[_Identity] = []
    for i, raw in enumerate(entries):
        dspec = _parse_drive(ck, raw, i, known, identities)
        if dspec is None:
            continue
        if dspec.id in drives:
            ck.add(f"drives[{i}]", f"duplicate drive id {dspec.id!r}")
            continue
        drives[dspec.id] = dspec
    return drives, identities


def _check_duplicate_runs(ck: _Checker, identities: list[_Identity]) -> None:
    """A participant in the same role, condition and run in two drives."""
    slots: dict[tuple[str, str, int, str], str] = {}
    for did, cond, runs, people in identities:
        for role in ROLES:
            pid = people.get(role)
            if pid is None:
                continue
            for run in sorted(set(runs)):
                key = (pid, cond, run, role)
                if key in slots:
                    ck.add(
                        f"drive {did!r}",
                        f"duplicate run: participant {pid!r} is {role} in condition {cond!r} "
                        f"run {run} in drives {slots[key]!r} and {did!r}",
                    )
                else:
                    slots[key] = did


def _check_participants_have_drives(
    ck: _Checker, participants: Mapping[str, Participant], raw_drives: list[Any]
) -> None:
    """Every participant is the driver or the passenger of some drive (as written, valid or not)."""
    seen_people: set[str] = set()
    for raw in raw_drives:
        if isinstance(raw, dict):
            for role in ROLES:
                if isinstance(raw.get(role), str):
                    seen_people.add(raw[role])
    for pid in participants:
        if pid not in seen_people:
            ck.add(f"participant {pid!r}", "has no drives (neither driver nor passenger in any drive)")


# ====================================================================== public entry points
def parse_manifest(
    data: Mapping[str, Any],
    root: str | Path,
    *,
    path: str | Path | None = None,
    check_files: bool = True,
) -> Session:
    """Validate an already-parsed manifest (a TOML document as a dict) and build a :class:`Session`.

    Parameters
    ----------
    data
        The manifest content (what :func:`tomllib.load` returns).
    root
        Folder against which relative paths are resolved.
    path
        Manifest path recorded in the session (default ``root / "session.toml"``).
    check_files
        Check that every referenced file exists (default true).

    Raises
    ------
    ManifestError
        With every problem found in ``.problems``.
    """
    root = Path(root).resolve()
    mpath = Path(path).resolve() if path is not None else root / MANIFEST_NAME
    ck = _Checker(root, check_files)
    if not isinstance(data, Mapping):
        raise ManifestError(
            f"{mpath}: invalid session manifest", [f"expected a TOML table, found {_show(data)}"]
        )
    ck.keys(data, "top level", _TOP_KEYS)
    schema = ck.get(data, "schema", "top level", int, default=1)
    if schema != 1:
        ck.add("top level", f"key 'schema': only schema 1 exists, found {schema!r}")
    header = _parse_session_table(ck, data.get("session"))
    analysis = _parse_analysis(ck, data.get("analysis"))
    known = _Known()
    _parse_sensors(ck, _array_of_tables(ck, data, "sensors"), known)
    _parse_participants(ck, _array_of_tables(ck, data, "participants"), known)
    raw_drives = _array_of_tables(ck, data, "drives")
    drives, identities = _parse_drives(ck, raw_drives, known)
    _check_duplicate_runs(ck, identities)
    _check_after(ck, drives)
    _check_one_recording_per_role(ck, drives)
    _check_participants_have_drives(ck, known.participants, raw_drives)
    if ck.problems or header.name is None:
        n = len(ck.problems)
        raise ManifestError(
            f"{mpath}: invalid session manifest ({n} problem{'s' if n != 1 else ''})", ck.problems
        )
    return Session(
        path=mpath,
        root=root,
        name=header.name,
        date=header.date,
        description=header.description,
        metadata=header.metadata,
        analysis=analysis,
        sensors=known.sensors,
        participants=known.participants,
        drives=drives,
    )


def load_session(path: str | Path) -> Session:
    """Read and validate a session manifest; every problem is reported at once.

    Parameters
    ----------
    path
        The ``session.toml`` file or the session folder holding it.

    Returns
    -------
    Session
        The validated session with absolute paths.

    Raises
    ------
    ManifestError
        When the manifest is missing, is not valid TOML, or has any problem (all listed in
        ``.problems``).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (d / "session.toml").write_text('[session]\\nname = "x"\\n')
    >>> try:
    ...     load_session(d)
    ... except ManifestError as err:
    ...     print(len(err.problems) >= 3)
    True
    """
    p = Path(path)
    if p.is_dir():
        p = p / MANIFEST_NAME
    if not p.is_file():
        raise ManifestError(
            describe(
                "session manifest not found",
                file=p,
                expected=f"a {MANIFEST_NAME} file (or a folder holding one)",
                found="no such file",
            )
        )
    from msdata.io import TomlTooDeepError, toml_loads

    try:
        data = toml_loads(p.read_bytes().decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError, TomlTooDeepError) as err:
        from msdata.io import RESAVE_UTF8, utf16_text

        wide = utf16_text(p.read_bytes()[:4096])
        if wide is not None or isinstance(err, UnicodeDecodeError):
            raise ManifestError(
                describe(
                    "session manifest is not UTF-8 text",
                    file=p,
                    expected="UTF-8 TOML",
                    found=wide or f"bytes that are not UTF-8 ({err})",
                    fix=RESAVE_UTF8,
                )
            ) from err
        raise ManifestError(
            describe("session manifest is not valid TOML", file=p, expected="TOML 1.0", found=str(err))
        ) from err
    except OSError as err:
        raise ManifestError(
            describe("cannot read the session manifest", file=p, found=err.strerror or str(err))
        ) from err
    return parse_manifest(data, p.parent, path=p)
