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

The package, from the top (a module imports only those below it, ``[tool.importlinter]``):

- :mod:`~msdata.session.manifest`: reading the TOML, the sections in order, the checks across drives;
- :mod:`~msdata.session.drives`: ``[[drives]]`` (streams, runs, occupants, ratings, still periods);
- :mod:`~msdata.session.segmentation` (windows, event tables) and :mod:`~msdata.session.sensors`
  (``[[sensors]]``, mountings, clocks);
- :mod:`~msdata.session.paths`: path resolution and the checks of a recording's file;
- :mod:`~msdata.session.checker`: keys and types, the problems collected;
- :mod:`~msdata.session.model`: the session model (the dataclasses above);
- :mod:`~msdata.session.wording`: how found values and "did you mean" hints are written.
"""

from __future__ import annotations

from msdata.session.manifest import MANIFEST_NAME, load_session, parse_manifest
from msdata.session.model import (
    CLOCK_METHODS,
    CLOCK_SIGNALS,
    FIT_MISC_BY,
    HEAD_ROLL_RMS,
    MOUNTING_ESTIMATE,
    MSI_QUANTITIES,
    ROLES,
    SENSOR_KINDS,
    SOURCE_QUANTITIES,
    WINDOW_ORIGINS,
    XCORR_QUARTER_PERIOD,
    AnalysisDefaults,
    ClockSpec,
    DriveSpec,
    Mounting,
    Participant,
    RunWindowSpec,
    SegmentationSpec,
    SensorKind,
    SensorSpec,
    Session,
    SourceSpec,
    StreamSpec,
    stream_label,
)
from msdata.session.segmentation import EVENT_UNITS

__all__ = [
    "CLOCK_METHODS",
    "CLOCK_SIGNALS",
    "EVENT_UNITS",
    "FIT_MISC_BY",
    "HEAD_ROLL_RMS",
    "MANIFEST_NAME",
    "MOUNTING_ESTIMATE",
    "MSI_QUANTITIES",
    "ROLES",
    "SENSOR_KINDS",
    "SOURCE_QUANTITIES",
    "WINDOW_ORIGINS",
    "XCORR_QUARTER_PERIOD",
    "AnalysisDefaults",
    "ClockSpec",
    "DriveSpec",
    "Mounting",
    "Participant",
    "RunWindowSpec",
    "SegmentationSpec",
    "SensorKind",
    "SensorSpec",
    "Session",
    "SourceSpec",
    "StreamSpec",
    "load_session",
    "parse_manifest",
    "stream_label",
]
