"""Stage 8, grading: how serious each finding is for this drive's numbers.

The readers and the stages grade what they see alone; here the drive's context decides:

1. A finding about a stream that no metric uses (a head accelerometer while ``gia_source =
   "vehicle"``) is ``info``, a critical one (the file cannot be read) a ``warning``: it cannot change a
   number. The message says so.
2. The reader's ``gap`` (a ``warning``, its default in :mod:`msdata.findings`) is ``info``: the clocks
   stage says what the analysis does with every gap (``gap_interpolated``, info, up to ``max_gap_s``;
   ``gap_masked``, a warning, beyond).
3. ``lost_packets`` (a ``warning``) is ``info`` when no gap of that stream is masked (every one is
   bridged).
4. Where the vehicle IMU does not record what a signal needs (an axis given as not recorded,
   ``axis_not_recorded``; no orientation, ``vehicle_orientation``: a CAN export alone), ``signal_missing``
   (critical) and ``head_coverage`` (error) about the vehicle IMU or a head rigid with the car are
   ``info``: the analysis is as complete as the data allows and nothing can be acted on. The message
   names what is not recorded. (``vehicle_orientation`` is ``info`` already where the IMU has no yaw
   rate either: the frames stage grades it.) The roles of those heads are the drive result's
   ``not_recorded`` (:func:`not_recorded_roles`): the exposures read that, not these severities.

Nothing else changes: a finding keeps its code, count and context. The severities a finding starts with
are the registry's (:class:`msdata.findings.Code`: each code's default, or one of its registered
``severities`` where the stage grades it by what it sees alone).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import replace
from typing import TYPE_CHECKING

from msdata.errors import Finding, Severity
from msdata.findings import Code

if TYPE_CHECKING:
    from msdata.pipeline.options import DriveOptions
    from msdata.session import DriveSpec

__all__ = ["grade_findings", "not_recorded_roles", "used_streams"]


def used_streams(drive: DriveSpec, options: DriveOptions) -> set[str]:
    """Labels of the streams some metric of the drive uses: the vehicle IMU, the head orientations, and
    the head accelerometers when ``gia_source = "head_acc"``."""
    used = {"vehicle_imu"}
    used.update(s.label for s in drive.head_orientation.values())
    if options.gia_source == "head_acc":
        used.update(s.label for s in drive.head_acc.values())
    return used


_NOT_RECORDED = (Code.AXIS_NOT_RECORDED, Code.VEHICLE_ORIENTATION)  # keys of _LACKS
_FOLLOWS = (Code.SIGNAL_MISSING, Code.HEAD_COVERAGE)


_LACKS = {
    str(Code.AXIS_NOT_RECORDED): "an axis not recorded",
    str(Code.VEHICLE_ORIENTATION): "no orientation",
}


def _not_recorded(found: list[Finding]) -> str:
    """What the vehicle IMU does not record, from the codes of its ``axis_not_recorded`` and
    ``vehicle_orientation`` findings (their messages say which axis; nothing is parsed from them); ""
    when it records everything."""
    what = [
        f"{_LACKS[f.code]}: {f.code}"
        for f in found
        if f.code in _NOT_RECORDED and f.stream in (None, "vehicle_imu")
    ]
    return "; ".join(dict.fromkeys(what))


def not_recorded_roles(found: Iterable[Finding], drive: DriveSpec) -> tuple[str, ...]:
    """The roles whose head data the vehicle IMU does not record (rule 4): the heads rigid with the car
    (``drive.vehicle_heads``) when the IMU lacks an axis or an orientation (``found``: the drive's
    findings); ``()`` when it records everything. Their missing metrics and drive model are as complete
    as the data allows (:attr:`msdata.pipeline.DriveResult.not_recorded`)."""
    return drive.vehicle_heads if _not_recorded(list(found)) else ()


def _as_data_allows(found: list[Finding], drive: DriveSpec) -> list[Finding]:
    """Rule 4: findings that follow from what the vehicle IMU does not record graded ``info``."""
    lacks = _not_recorded(found)
    if not lacks:
        return found
    rigid = not_recorded_roles(found, drive)
    note = f"the vehicle IMU records no such data ({lacks}): as complete as the data allows"
    out = []
    for f in found:
        about_vehicle = f.stream == "vehicle_imu" or (f.role in rigid and f.stream is None)
        if f.code in _FOLLOWS and about_vehicle and f.severity != "info":
            out.append(replace(f, severity="info", message=f"{f.message} [{note}]"))
        else:
            out.append(f)
    return out


def grade_findings(findings: Iterable[Finding], drive: DriveSpec, options: DriveOptions) -> list[Finding]:
    """The findings with their severity set by the rules of this module."""
    found = _as_data_allows(list(findings), drive)
    declared = {s.label for s in drive.streams()}
    unused = declared - used_streams(drive, options)
    masked = {f.stream for f in found if f.code == Code.GAP_MASKED}
    lost = Code.LOST_PACKETS
    out = []
    for f in found:
        if f.stream in unused and f.severity != "info":
            sev: Severity = "warning" if f.severity == "critical" else "info"
            note = f"no metric uses this sensor (gia_source = {options.gia_source!r})"
            out.append(replace(f, severity=sev, message=f"{f.message} [{note}]"))
        elif f.code == Code.GAP and f.severity == Code.GAP.severity:
            note = "gap_interpolated and gap_masked say what the analysis does with these gaps"
            out.append(replace(f, severity="info", message=f"{f.message} [{note}]"))
        elif f.code == lost and f.severity == lost.severity and f.stream not in masked:
            note = f"every gap is bridged by interpolation (≤ max_gap_s = {options.max_gap_s:g} s)"
            out.append(replace(f, severity="info", message=f"{f.message} [{note}]"))
        else:
            out.append(f)
    return out
