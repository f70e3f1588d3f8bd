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

__all__ = ["grade_findings", "used_streams"]


def used_streams(drive: DriveSpec, options: DriveOptions) -> set[str]:
    """Labels of the streams some metric of the drive uses: the vehicle IMU, the head orientations, and
    the head accelerometers when ``gia_source = "head_acc"``."""
    used = {"vehicle_imu"}
    used.update(s.label for s in drive.head_orientation.values())
    if options.gia_source == "head_acc":
        used.update(s.label for s in drive.head_acc.values())
    return used


def grade_findings(findings: Iterable[Finding], drive: DriveSpec, options: DriveOptions) -> list[Finding]:
    """The findings with their severity set by the rules of this module."""
    found = list(findings)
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
