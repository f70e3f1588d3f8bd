"""Stage 1, load: read every stream of a drive (``msdata.io``) and apply the manifest's overrides."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from msdata.errors import Finding, with_context

if TYPE_CHECKING:
    from msdata.session import DriveSpec, StreamSpec
    from msdata.stream import Stream

__all__ = ["Loaded", "load_streams"]


@dataclass
class Loaded:
    """The streams of one drive as read.

    Attributes
    ----------
    specs
        Stream label → its manifest entry, for every stream the drive declares.
    streams
        Label → the stream, for those that could be read.
    findings, log
        What the readers found (a file that cannot be read is a ``file_unreadable`` critical
        finding), and the processing steps.
    """

    specs: dict[str, StreamSpec]
    streams: dict[str, Stream]
    findings: list[Finding] = field(default_factory=list)
    log: list[str] = field(default_factory=list)


def read_stream(spec: StreamSpec) -> Stream:
    """One stream as the manifest entry says (reader, topic, options)."""
    from msdata.io import load_stream

    opts = dict(spec.options)
    if spec.format is not None:
        opts["format"] = spec.format
    return load_stream(spec.path, spec.stream, **opts)


def apply_overrides(s: Stream, spec: StreamSpec) -> Stream:
    """The manifest's reference frame, sensor axes and nominal rate over what the reader says."""
    changes: dict[str, Any] = {}
    log = []
    if spec.reference_frame is not None and s.reference_frame != spec.reference_frame:
        changes["reference_frame"] = spec.reference_frame
        log.append(f"manifest: reference frame {s.reference_frame!r} → {spec.reference_frame!r}")
    if spec.sensor_axes is not None and s.sensor_axes != spec.sensor_axes:
        changes["sensor_axes"] = spec.sensor_axes
        log.append(f"manifest: sensor axes {s.sensor_axes!r} → {spec.sensor_axes!r}")
    if spec.rate_hz is not None and not s.nominal_rate_hz:
        changes["nominal_rate_hz"] = spec.rate_hz
        log.append(f"manifest: nominal rate {spec.rate_hz:g} Hz")
    return s.replace(**changes).with_log(*log) if changes else s


def load_streams(drive: DriveSpec, streams: Mapping[str, Stream] | None = None) -> Loaded:
    """Read every stream of ``drive`` (``streams`` gives already-loaded ones by label).

    A broken file is a ``file_unreadable`` critical finding, never an exception, so that a batch goes on.
    """
    specs = {s.label: s for s in drive.streams()}
    out = Loaded(specs, {})
    for label, spec in specs.items():
        ctx: dict[str, Any] = {"drive": drive.id, "stream": label, "role": spec.role}
        try:
            s = streams[label] if streams is not None and label in streams else read_stream(spec)
            s = apply_overrides(s, spec)
        except Exception as err:  # a broken file must not stop the other drives
            out.findings.append(
                Finding(
                    "critical",
                    "file_unreadable",
                    f"{type(err).__name__}: {err}",
                    source=str(spec.path),
                    **ctx,
                )
            )
            continue
        out.streams[label] = s
        out.findings.extend(with_context(s.findings, **ctx))
        out.log.append(f"loaded {label}: {s!r}")
    return out
