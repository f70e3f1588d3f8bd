"""A role from several sources: their quantities merged onto the first source's timeline (load stage).

A role of a drive may list several sources (``vehicle_imu = [{...}, {...}]``): the streams of one phone
log (SensorLog's ``accelerometer``, ``gyro`` and ``motion``), an Android app's separate files, or a phone
and a CAN export. :func:`merge_sources` makes one stream of them:

- **which source gives what**: each quantity (``acc``, ``gyr``, ``orientation``, every extra channel)
  comes from exactly one source: the source's ``quantities`` when given, else the first source (in
  manifest order) that has it; a later source's copy is not used (``source_quantity_unused``, info);
- **clocks**: a later source's clock is mapped onto the first source's timeline by its ``clock``
  setting (default ``"shared"``: the same device; ``"xcorr"`` is estimated against the first source,
  :func:`msdata.align.estimate_clock`; ``a_y`` reads the first source through the role's mounting when
  it is given, else along a provisional left axis (up from gravity, left from the yaw rate: the gyro of
  an earlier source joins the first source for it, :func:`msdata.align.provisional_left`), a source
  without vectors of its own in its own axes: a CAN export's are the vehicle's);
- **interpolation** onto the first source's sample times with :func:`msdata.align.resample`: linear for
  vectors and extras, SLERP for orientations, a zero-phase anti-alias low-pass at 0.4 × the first
  source's rate when the source is faster; gaps longer than ``max_gap_s`` and times outside the
  source's span are NaN. A course angle (an extra named ``course`` / ``bearing``, degrees) is
  interpolated unwrapped, so 359° → 1° passes through 0°, not 180°;
- **axes**: every source of acc, gyr and orientation must share the sensor axes (``sensor_axes``) and the
  vector frame (``vector_frame``); the orientation keeps its own reference frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from msdata.align import apply_clock, estimate_clock, resample
from msdata.errors import DataQualityError, Finding, describe
from msdata.findings import Code
from msdata.session import MOUNTING_ESTIMATE

if TYPE_CHECKING:
    from msdata.align import ClockEstimate
    from msdata.session import StreamSpec
    from msdata.stream import Stream

__all__ = ["Merged", "merge_sources"]

_MOTION = {"acc": "acc", "gyr": "gyr", "orientation": "quat"}


@dataclass
class Merged:
    """The merged stream of a role, how each later source's clock was mapped, what came from where."""

    stream: Stream
    clocks: dict[str, ClockEstimate] = field(default_factory=dict)
    provided: dict[str, str] = field(default_factory=dict)
    findings: list[Finding] = field(default_factory=list)
    log: list[str] = field(default_factory=list)


def _has(s: Stream, q: str) -> bool:
    return (getattr(s, _MOTION[q]) is not None) if q in _MOTION else q in s.extras


def _claims(spec: StreamSpec, streams: list[Stream], merged: Merged) -> list[list[str]]:
    """Per source the quantities it provides (first come, first served unless ``quantities`` says)."""
    sources = [spec.first_source(), *spec.sources]
    taken: dict[str, int] = {}
    out: list[list[str]] = []
    for i, (src, s) in enumerate(zip(sources, streams, strict=True)):
        label = spec.source_label(i)
        have = [q for q in (*_MOTION, *s.extras) if _has(s, q)]
        want = list(src.quantities) or have
        mine = []
        for q in want:
            if not _has(s, q):
                raise s.missing(
                    f"source {i + 1} of {spec.label} lacks a quantity it is to provide",
                    field=f"quantities = {list(src.quantities)}",
                    expected=repr(q),
                )
            if q in taken:
                if src.quantities:
                    raise DataQualityError(
                        describe(
                            f"two sources of {spec.label} provide {q!r}",
                            file=src.path,
                            field="quantities",
                            expected="each quantity from exactly one source",
                            found=f"{q!r} from sources {taken[q] + 1} and {i + 1}",
                            fix="list each quantity in one source's quantities = [...]",
                        )
                    )
                merged.findings.append(
                    Code.SOURCE_QUANTITY_UNUSED.finding(
                        f"{q} of source {i + 1} ({s.name!r}) is not used: source {taken[q] + 1} provides it "
                        "(choose with quantities = [...])",
                        source=str(src.path),
                        stream=spec.label,
                    )
                )
                continue
            taken[q] = i
            mine.append(q)
        out.append(mine)
        merged.provided.update(dict.fromkeys(mine, label))
    return out


def _axes(spec: StreamSpec, streams: list[Stream], claims: list[list[str]]) -> tuple[str, str]:
    """The sensor axes and vector frame shared by every source of acc, gyr and orientation."""
    axes = {s.sensor_axes for s, c in zip(streams, claims, strict=True) if set(c) & set(_MOTION)}
    known = axes - {"unknown"}
    frames = {s.vector_frame for s, c in zip(streams, claims, strict=True) if {"acc", "gyr"} & set(c)}
    if len(known) > 1 or len(frames) > 1:
        raise DataQualityError(
            describe(
                f"the sources of {spec.label} are in different axes",
                file=spec.path,
                field="sensor_axes / vector_frame",
                expected="one set of sensor axes and one vector frame for every source of acc, gyr and "
                "orientation (they are merged into one stream with one mounting)",
                found=f"sensor axes {sorted(axes)}, vector frames {sorted(frames)}",
                fix="take only the extras (e.g. quantities = ['speed']) from a source in other axes",
            )
        )
    return (known.pop() if known else "unknown"), (frames.pop() if frames else "sensor")


def _is_course(s: Stream, key: str) -> bool:
    """A course angle in degrees (an extra named like ``course`` or ``bearing``)."""
    named = "course" in key.lower() or "bearing" in key.lower()
    return named and not s.extras_units.get(key, "deg").lower().startswith("rad")


def _unwrap_angles(s: Stream) -> Stream:
    """Course angles (degrees) unwrapped so that linear interpolation follows the shorter way."""
    ex = dict(s.extras)
    for k, v in s.extras.items():
        if _is_course(s, k):
            a = np.asarray(v, dtype=np.float64)
            ok = np.isfinite(a) & (a >= 0)
            out = np.full(a.size, np.nan)
            out[ok] = np.degrees(np.unwrap(np.radians(a[ok])))
            ex[k] = out
    return s.replace(extras=ex)


def _clock_mountings(spec: StreamSpec, mine: list[str]) -> tuple[Any, Any]:
    """The rotations the ``a_y`` clock signal reads the first source and a further one in: the role's
    mounting when given (:data:`~msdata.session.MOUNTING_ESTIMATE` when it is to be estimated: a
    provisional left axis, else the
    sensor's own axes), the same for a further source
    that provides vectors (it shares the first source's axes), and its own axes for one that does not (a
    CAN export giving only its speed: vehicle axes)."""
    first: Any = MOUNTING_ESTIMATE if spec.mounting.estimate else spec.mounting.rotation()
    return first, (first if {"acc", "gyr"} & set(mine) else None)


def _onto_first(
    first: Stream, s: Stream, spec: StreamSpec, index: int, mine: list[str], max_gap_s: float, merged: Merged
) -> Stream:
    """Source ``index`` (≥ 1) mapped onto the first source's clock and interpolated at its samples."""
    src, label = spec.sources[index - 1], spec.source_label(index)
    est, fnd = estimate_clock(
        first,
        s,
        src.clock,
        label=label,
        rate_hz=100.0,
        default_signal="yaw_rate",
        mountings=_clock_mountings(spec, mine),
    )
    merged.clocks[label] = est
    merged.findings.extend(f.at(stream=spec.label, role=spec.role) for f in fnd)
    mapped = apply_clock(s, first.epoch_ns, est.offset_s, est.drift_ppm)
    res = resample(_unwrap_angles(mapped), np.asarray(first.t), max_gap_s=max_gap_s, label=label)
    new = res.findings[len(s.findings) :]
    merged.findings.extend(f.at(stream=spec.label, role=spec.role) for f in new)
    merged.log.extend(f"{label}: {line}" for line in res.log[len(mapped.log) :])
    ex = {k: (np.mod(v, 360.0) if _is_course(s, k) else v) for k, v in res.extras.items()}
    return res.replace(extras=ex)


def merge_sources(spec: StreamSpec, streams: list[Stream], *, max_gap_s: float = 0.1) -> Merged:
    """Merge the sources of one role (``streams``: as read, the first source's first) onto the first
    source's timeline (see the module notes).

    Raises
    ------
    DataQualityError
        A source lacks a quantity it is to provide, two sources are to provide one quantity, or the
        sources of acc, gyr and orientation are in different axes.
    """
    first = streams[0]
    merged = Merged(first)
    claims = _claims(spec, streams, merged)
    axes, vframe = _axes(spec, streams, claims)
    parts: dict[str, Any] = {"acc": None, "gyr": None, "quat": None}
    extras: dict[str, Any] = {}
    units: dict[str, str] = {}
    ref = first.reference_frame
    sources = [spec.first_source(), *spec.sources]
    for i, (src, s, mine) in enumerate(zip(sources, streams, claims, strict=True)):
        against = first if parts["gyr"] is None or first.gyr is not None else first.replace(gyr=parts["gyr"])
        on = s if i == 0 else _onto_first(against, s, spec, i, mine, max_gap_s, merged)
        for q in mine:
            if q in _MOTION:
                parts[_MOTION[q]] = getattr(on, _MOTION[q])
                if q == "orientation":
                    ref = s.reference_frame
            else:
                extras[q] = on.extras[q]
                if q in s.extras_units:
                    units[q] = s.extras_units[q]
        merged.log.append(
            f"{spec.source_label(i)} ({s.name!r}, {src.path.name}): " + (", ".join(mine) or "nothing")
        )
    merged.stream = first.replace(
        **parts,
        extras=extras,
        extras_units=units,
        reference_frame=ref,
        sensor_axes=axes,
        vector_frame=vframe,
        findings=(),
    ).with_log(*merged.log)
    return merged
