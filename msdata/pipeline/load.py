"""Stage 1, load: read every stream of a drive (``msdata.io``), apply the manifest's overrides, merge a
role's sources (:mod:`msdata.pipeline.sources`) and put earth-axis vectors back into body axes.

**Earth-axis data** (``vector_frame = "earth"``: acc and gyr given in the earth frame of the stream,
e.g. an Android app writing world-frame values) are rotated before anything else:

1. with the stream's orientation (``reference_from_sensor``, in the same frame as the vectors, including
   ``"ZUP"``: z up, heading arbitrary), back into the sensor's axes; the mounting then applies as usual;
2. else, for the vehicle IMU, with the heading of a GNSS course (an extra ``course`` / ``bearing``,
   degrees clockwise from north, or ``vel_e`` / ``vel_n``; vectors in ENU, NWU or NED) into the axes of
   a level vehicle: x along the direction of travel, y left, z up; the mounting is then identity
   (``Loaded.body_axes``);
3. else, for the vehicle IMU with acc and gyr in a frame with a known vertical (``ZUP`` too), with a
   heading estimated from the data (:func:`msdata.ahrs.estimate_heading`: the horizontal direction of
   the acceleration while braking and speeding up in a straight line, followed through the turns by the
   integrated vertical rotation rate) into the axes of a level vehicle as in 2., with a
   ``heading_estimated`` finding giving its spread;
4. else only the vertical component is known: the horizontal axes are NaN, so the lateral and
   longitudinal metrics are NaN, with a critical ``earth_axes_not_rotated`` finding saying what is
   missing. Never numbers from the wrong axes.

**Orientation from acc + gyro**: a vehicle IMU or head sensor with an accelerometer and a gyroscope but no
orientation gets one estimated (:func:`msdata.ahrs.with_estimated_orientation`, on the stream as read,
after the plausibility masks; reference ``"ZUP"``), with an ``orientation_estimated`` info finding that
says what the filter did.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from msdata._arrays import finite_rows
from msdata.ahrs import HEADING_MIN_S, estimate_heading, with_estimated_orientation
from msdata.errors import Finding, Severity, with_context
from msdata.findings import Code
from msdata.frames import (
    course_heading,
    earth_vectors_to_sensor,
    earth_vectors_to_vehicle,
    enu_from_reference,
    rotate,
)
from msdata.pipeline.sources import merge_sources
from msdata.stream import EARTH_FRAMES, HEADING_FRAMES, WALL_CLOCK_MIN_NS

if TYPE_CHECKING:
    from msdata.align import ClockEstimate
    from msdata.session import DriveSpec, SourceSpec, StreamSpec
    from msdata.stream import Stream

__all__ = [
    "FROZEN_KINDS",
    "FROZEN_S",
    "HEADING_SPREAD_WARN_DEG",
    "PLAUSIBLE_LIMITS",
    "Loaded",
    "load_streams",
    "plausibility",
    "to_body_axes",
    "zones_required",
]

PLAUSIBLE_LIMITS: dict[str, tuple[float, float]] = {
    "vehicle_imu": (80.0, 6.0),
    "head_orientation": (80.0, 30.0),
    "head_acc": (80.0, 30.0),
}
"""(|acc| m/s², |gyr| rad/s) beyond which a sample of a sensor of that kind is impossible in a car
ride: 80 m/s² ≈ 8 g (braking, cornering and the worst pothole stay within 2–3 g at the seat and head;
the stream's own limit, ``msdata.stream.MAX_ACC_M_S2``, is a sensor's 100 g); 6 rad/s ≈ 340 °/s for
the car, 30 rad/s ≈ 1700 °/s for a head (fast head turns reach 10 rad/s). Masked with a finding."""

FROZEN_S = 10.0
"""A head sensor whose every recorded value repeats unchanged for this long (s) is frozen: a living
head is never that still (breathing, pulse, tremor) and a real sensor always carries noise. Those
samples are masked with a ``sensor_frozen`` finding. Ten seconds, twice a usual still period, so that
a noise-free (simulated) or coarsely quantised orientation holding still through a stop is not taken
for a frozen logger."""

HEADING_SPREAD_WARN_DEG = 10.0
"""A heading estimated from the data whose spread (°) exceeds this is a warning, else info."""

FROZEN_KINDS = frozenset({"head_orientation", "head_acc"})
"""The sensor kinds checked for frozen stretches. Not the vehicle: a parked car's CAN-derived or
filtered signals (and noise-free simulated logs) legitimately repeat exactly through a stop."""


@dataclass
class Loaded:
    """The streams of one drive as read.

    Attributes
    ----------
    specs
        Stream label → its manifest entry, for every stream the drive declares.
    streams
        Label → the stream (its sources merged, earth-axis vectors rotated), for those that could be read.
    source_clocks
        Source label (``"vehicle_imu#2"``, :meth:`msdata.session.StreamSpec.source_label`) → how that
        further source's clock was mapped onto the first source's timeline.
    body_axes
        Label → why its acc and gyr are already in body axes (earth-axis data rotated with a GNSS
        course): its mounting is the identity.
    findings, log
        What the readers found (a file that cannot be read is a ``file_unreadable`` critical
        finding), and the processing steps.
    """

    specs: dict[str, StreamSpec]
    streams: dict[str, Stream]
    source_clocks: dict[str, ClockEstimate] = field(default_factory=dict)
    body_axes: dict[str, str] = field(default_factory=dict)
    findings: list[Finding] = field(default_factory=list)
    log: list[str] = field(default_factory=list)


def read_stream(spec: StreamSpec | SourceSpec, cache: dict[str, list[Stream]] | None = None) -> Stream:
    """One stream as the manifest entry says (reader, topic, options); ``cache`` keeps the files already
    read (several sources in one file are read once)."""
    from msdata.io import load, select_stream  # lazy: msdata.io (start-up)

    opts = dict(spec.options)
    if spec.format is not None:
        opts["format"] = spec.format
    key = f"{spec.path}|{sorted(opts.items())!r}"
    if cache is None or key not in cache:
        streams = load(spec.path, **opts)
        if cache is None:
            return select_stream(streams, spec.stream, spec.path)
        cache[key] = streams
    return select_stream(cache[key], spec.stream, spec.path)


def apply_overrides(s: Stream, spec: StreamSpec | SourceSpec) -> Stream:
    """The manifest's reference frame, sensor axes, vector frame and nominal rate over the reader's."""
    changes: dict[str, Any] = {}
    log = []
    for key in ("reference_frame", "sensor_axes", "vector_frame"):
        val = getattr(spec, key)
        if val is not None and getattr(s, key) != val:
            changes[key] = val
            log.append(f"manifest: {key.replace('_', ' ')} {getattr(s, key)!r} → {val!r}")
    if spec.rate_hz is not None and not s.nominal_rate_hz:
        changes["nominal_rate_hz"] = spec.rate_hz
        log.append(f"manifest: nominal rate {spec.rate_hz:g} Hz")
    return s.replace(**changes).with_log(*log) if changes else s


def to_body_axes(s: Stream, *, vehicle: bool) -> tuple[Stream, str | None, list[Finding]]:
    """Earth-axis acc/gyr (``vector_frame = "earth"``) back in sensor axes, or in vehicle axes (see the
    module notes). Returns the stream (``vector_frame = "sensor"``), why its vectors are already in body
    axes (``None`` when they are in sensor axes) and the findings."""
    if s.vector_frame != "earth":
        return s, None, []
    vec = {k: getattr(s, k) for k in ("acc", "gyr") if getattr(s, k) is not None}
    ref = s.reference_frame
    if s.quat is not None and ref != "unknown" and finite_rows(s.quat).any():
        out = {k: earth_vectors_to_sensor(v, s.quat, reference_frame=ref) for k, v in vec.items()}
        msg = "earth-axis acc/gyr rotated into sensor axes with the stream's orientation"
        return s.replace(**out, vector_frame="sensor").with_log(msg), None, []
    heading = course_heading(s) if vehicle and ref in HEADING_FRAMES else None
    if heading is not None:
        out = {k: earth_vectors_to_vehicle(v, heading, reference_frame=ref) for k, v in vec.items()}
        why = "earth-axis acc/gyr rotated into the axes of a level vehicle with the GNSS course"
        return s.replace(**out, vector_frame="sensor", sensor_axes="FLU").with_log(why), why, []
    if vehicle and ref in EARTH_FRAMES and "acc" in vec and "gyr" in vec:
        return _estimated_heading(s, vec)
    return _vertical_only(s, vec, vehicle=vehicle)


def _estimated_heading(s: Stream, vec: dict[str, Any]) -> tuple[Stream, str | None, list[Finding]]:
    """Earth-axis vectors of a vehicle IMU without orientation or course, rotated into the axes of a level
    vehicle with the heading estimated from the data (:func:`msdata.ahrs.estimate_heading`): a
    ``heading_estimated`` finding (info, a warning beyond 10° of spread) says how well; without straight-
    line speeding up or braking, only the vertical is kept (:func:`_vertical_only`)."""
    ref = "ENU" if s.reference_frame == "ZUP" else s.reference_frame  # z up: its x serves as east
    up = {k: rotate(enu_from_reference(ref), v) for k, v in vec.items()}
    est = estimate_heading(s.t, up["acc"], up["gyr"])
    if est is None:
        return _vertical_only(s, vec, vehicle=True)
    out = {k: earth_vectors_to_vehicle(v, est.heading_rad, reference_frame=ref) for k, v in vec.items()}
    why = "earth-axis acc/gyr rotated into the axes of a level vehicle with a heading estimated from the data"
    sev: Severity = "warning" if est.spread_deg > HEADING_SPREAD_WARN_DEG else "info"
    msg = (
        f"acc/gyr are given in earth axes without an orientation or a GNSS course: {est.describe()}. "
        "Lateral and longitudinal accelerations are in the axes of a level vehicle along that heading"
    )
    finding = Code.HEADING_ESTIMATED.finding(msg, source=s.source, severity=sev)
    return s.replace(**out, vector_frame="sensor", sensor_axes="FLU").with_log(why), why, [finding]


def _vertical_only(s: Stream, vec: dict[str, Any], *, vehicle: bool) -> tuple[Stream, str, list[Finding]]:
    """Earth-axis vectors that cannot be rotated: the vertical component only, horizontal axes NaN."""
    ref = s.reference_frame if s.reference_frame in EARTH_FRAMES else "ENU"
    out = {}
    for k, v in vec.items():
        up = rotate(enu_from_reference(ref), v)[:, 2]
        out[k] = np.column_stack([np.full(up.size, np.nan), np.full(up.size, np.nan), up])
    why = "earth-axis acc/gyr without orientation or GNSS course: only the vertical component is known"
    finding = Code.EARTH_AXES_NOT_ROTATED.finding(
        "acc/gyr are given in earth axes and the stream has neither an orientation nor a GNSS course "
        f"(course/bearing or vel_e/vel_n){_why_no_heading(s, vec, vehicle)}: the horizontal axes of the "
        "vehicle are unknown, so lateral and longitudinal accelerations are NaN (only the vertical is kept). "
        "Fix: add the orientation (e.g. the rotation-vector file as a further source) or the GNSS course",
        source=s.source,
    )
    return s.replace(**out, vector_frame="sensor", sensor_axes="FLU").with_log(why), why, [finding]


def _why_no_heading(s: Stream, vec: dict[str, Any], vehicle: bool) -> str:
    """Why no heading could be estimated from the data, as a clause of the ``earth_axes_not_rotated``
    message."""
    if not vehicle:
        return ", and a heading is estimated from the data only for the vehicle IMU"
    if s.reference_frame not in EARTH_FRAMES:
        return ", and its reference frame is unknown, so not even the vertical axis is known"
    if "acc" not in vec or "gyr" not in vec:
        return ", and a heading estimate from the data needs both acc and gyr"
    return (
        f", and the data hold less than {HEADING_MIN_S:g} s of straight-line speeding up or braking to "
        "estimate the heading from"
    )


def plausibility(s: Stream, kind: str) -> tuple[Stream, list[Finding]]:
    """The stream with impossible and frozen samples masked (NaN), and the findings:
    ``implausible_values`` (warning: |acc| or |gyr| beyond :data:`PLAUSIBLE_LIMITS` of the sensor's
    kind) and ``sensor_frozen`` (warning: every recorded value of a head sensor, :data:`FROZEN_KINDS`,
    unchanged for ≥ :data:`FROZEN_S`)."""
    import dataclasses

    out: list[Finding] = []
    arrays = {k: getattr(s, k) for k in ("acc", "gyr", "quat") if getattr(s, k) is not None}
    new = {k: np.array(v, dtype=np.float64, copy=True) for k, v in arrays.items()}
    limits = PLAUSIBLE_LIMITS.get(kind)
    for name, limit, unit in (("acc", limits[0], "m/s²"), ("gyr", limits[1], "rad/s")) if limits else ():
        if name not in new:
            continue
        with np.errstate(invalid="ignore"):
            bad = np.linalg.norm(np.nan_to_num(new[name]), axis=1) > limit
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            new[name][bad] = np.nan
            msg = (
                f"{int(bad.sum())} {name} samples beyond {limit:g} {unit}, impossible for a {kind} in a car "
                f"(the first at {float(s.t[i]):.3f} s: {float(np.linalg.norm(arrays[name][i])):.3g}): masked"
            )
            out.append(Code.IMPLAUSIBLE_VALUES.finding(msg, int(bad.sum())))
    frozen = _frozen(s.t, list(new.values())) if kind in FROZEN_KINDS else np.zeros(len(s.t), bool)
    if frozen.any():
        for v in new.values():
            v[frozen] = np.nan
        spans = _spans(s.t, frozen)
        text = ", ".join(f"{a:.1f}–{b:.1f} s" for a, b in spans[:5]) + (" …" if len(spans) > 5 else "")
        msg = (
            f"the sensor repeats every value unchanged for {sum(b - a for a, b in spans):.1f} s in all "
            f"({text}; ≥ {FROZEN_S:g} s each): frozen, masked"
        )
        out.append(Code.SENSOR_FROZEN.finding(msg, int(frozen.sum())))
    if not out:
        return s, []
    return (
        dataclasses.replace(
            s, acc=new.get("acc", s.acc), gyr=new.get("gyr", s.gyr), quat=new.get("quat", s.quat)
        ),
        out,
    )


def _frozen(t: Any, arrays: list[Any]) -> Any:
    """Samples inside a stretch of ≥ FROZEN_S where every component of ``arrays`` repeats exactly."""
    n = len(t)
    if n < 3 or not arrays:
        return np.zeros(n, dtype=bool)
    rows = np.hstack([a.reshape(n, -1) for a in arrays])
    same = np.all((rows[1:] == rows[:-1]) | (np.isnan(rows[1:]) & np.isnan(rows[:-1])), axis=1)
    same &= ~np.all(np.isnan(rows[1:]), axis=1)  # masked rows are not a frozen sensor
    out = np.zeros(n, dtype=bool)
    edges = np.flatnonzero(np.diff(np.r_[0, same.astype(np.int8), 0]))
    for a, b in zip(edges[::2], edges[1::2], strict=True):  # same[a:b]: samples a … b repeat
        if t[b] - t[a] >= FROZEN_S:
            out[a : b + 1] = True
    return out


def _spans(t: Any, mask: Any) -> list[tuple[float, float]]:
    edges = np.flatnonzero(np.diff(np.r_[0, mask.astype(np.int8), 0]))
    return [(float(t[a]), float(t[b - 1])) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def _read_role(
    spec: StreamSpec,
    cache: dict[str, list[Stream]],
    max_gap_s: float,
    out: Loaded,
    seen: list[tuple[str, Stream]],
) -> Stream:
    """The role's stream: its first source, with the further ones merged onto its timeline (each
    source as read appended to ``seen`` under its source label)."""
    ctx: dict[str, Any] = {"stream": spec.label, "role": spec.role}
    sources = [spec.first_source(), *spec.sources]
    streams = []
    for i, src in enumerate(sources):
        s = apply_overrides(read_stream(src, cache), src)
        out.findings.extend(with_context(_of_source(s.findings, src, len(sources)), **ctx))
        streams.append(s)
        seen.append((spec.source_label(i), s))
    if len(streams) == 1:
        return streams[0]
    merged = merge_sources(spec, streams, max_gap_s=max_gap_s)
    out.source_clocks.update(merged.clocks)
    out.findings.extend(with_context(merged.findings, **ctx))
    out.log.extend(f"{spec.label}: {line}" for line in merged.log)
    return merged.stream


def _of_source(findings: Iterable[Finding], src: SourceSpec, n_sources: int) -> list[Finding]:
    """A reader's findings of one of a role's several sources, each message saying which (the role's
    label alone cannot: the three streams of a SensorLog file share one gap)."""
    if n_sources == 1:
        return list(findings)
    which = src.path.name + (f" [{src.stream}]" if src.stream else "")
    return [replace(f, message=f"{which}: {f.message}") for f in findings]


def load_streams(
    drive: DriveSpec, streams: Mapping[str, Stream] | None = None, *, max_gap_s: float = 0.1
) -> Loaded:
    """Read every stream of ``drive`` (``streams`` gives already-loaded ones by label), merge each role's
    sources (gaps up to ``max_gap_s`` bridged) and rotate earth-axis vectors (module notes).

    A broken file is a ``file_unreadable`` critical finding, never an exception, so that a batch goes on.
    """
    specs = {s.label: s for s in drive.streams()}
    out = Loaded(specs, {})
    cache: dict[str, list[Stream]] = {}
    seen: list[tuple[str, Stream]] = []
    for label, spec in specs.items():
        ctx: dict[str, Any] = {"drive": drive.id, "stream": label, "role": spec.role}
        n0 = len(out.findings)
        try:
            if streams is not None and label in streams:
                s = apply_overrides(streams[label], spec)
                out.findings.extend(with_context(s.findings, **ctx))
                seen.append((label, s))
            else:
                s = _read_role(spec, cache, max_gap_s, out, seen)
            s, why, fnd = to_body_axes(s, vehicle=spec.kind == "vehicle_imu")
            s, checked = plausibility(s, spec.kind)
            s, oriented = with_estimated_orientation(s, spec.kind)
            fnd = [*fnd, *checked, *oriented]
        except Exception as err:  # a broken file must not stop the other drives
            out.findings.append(
                Code.FILE_UNREADABLE.finding(
                    f"{type(err).__name__}: {err}",
                    source=str(spec.path),
                    **ctx,
                )
            )
            continue
        out.findings[n0:] = with_context(out.findings[n0:], drive=drive.id)
        out.findings.extend(with_context(fnd, **ctx))
        if why is not None:
            out.body_axes[label] = why
        out.streams[label] = s
        out.log.append(f"loaded {label}: {s!r}")
        out.log.extend(
            f"{label}: {line}"
            for line in s.log
            if line.startswith(("manifest:", "earth-axis", "orientation estimated", "vehicle_imu", "head_"))
        )
    out.findings = zones_required(out.findings, seen)
    return out


def zones_required(findings: list[Finding], seen: list[tuple[str, Stream]]) -> list[Finding]:
    """The findings with every ``time_zone_assumed`` (naive date-times read as UTC) made a critical
    ``time_zone_required`` when another source of the drive (``seen``: source label, stream as read) has
    absolute times (a wall clock, after 1990, not itself assumed UTC): read in the wrong zone, the two
    are whole hours apart. Without such a source the warning stays (nothing else depends on the zone)."""
    assumed = {id(s) for _, s in seen if any(f.code == Code.TIME_ZONE_ASSUMED for f in s.findings)}
    absolute = [lab for lab, s in seen if id(s) not in assumed and s.start_ns >= WALL_CLOCK_MIN_NS]
    if not assumed or not absolute:
        return findings
    others = ", ".join(dict.fromkeys(absolute))
    out = []
    for f in findings:
        if f.code == Code.TIME_ZONE_ASSUMED:
            msg = (
                f"timezone is required: {others} of this drive has absolute times, and date-times read in "
                f"the wrong zone are whole hours off them. {f.message}"
            )
            out.append(Code.TIME_ZONE_REQUIRED.instead_of(f, msg))
        else:
            out.append(f)
    return out
