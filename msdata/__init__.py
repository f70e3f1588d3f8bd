"""msdata: real-car IMU recordings to motion-sickness evidence.

Data flow (one way; each stage imports only the ones before it)::

    msdata.io        readers, one per format, all returning msdata.Stream
    msdata.session   the session manifest (session.toml)
    msdata.align     clock alignment, resampling, gaps;  msdata.segment  run segmentation
    msdata.frames    head orientation, head roll, head angular velocity, GIA in head axes
    msdata.metrics   per-run metrics;  msdata.svc  the 6-DOF SVC model;  msdata.sickness  ISO doses
    msdata.stats     Wilcoxon signed-rank statistics and the paper's comparisons
    msdata.report    per-participant and group PDF reports
    msdata.runner    the batch runner behind ``msdata run``;  msdata.cli  the command line

Units are SI inside (m/s², rad/s, s); degrees only at the edges. Frames: x forward, y left, z up.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from msdata.errors import (
        DataQualityError,
        Finding,
        FormatError,
        ManifestError,
        MsdataError,
        ParameterError,
        UnknownFormatError,
    )
    from msdata.io import load, load_stream
    from msdata.stream import Stream, build_stream

__version__ = "0.1.0"

__all__ = [
    "DataQualityError",
    "Finding",
    "FormatError",
    "ManifestError",
    "MsdataError",
    "ParameterError",
    "Stream",
    "UnknownFormatError",
    "__version__",
    "build_stream",
    "load",
    "load_stream",
]

# Everything is imported on first use, so that ``import msdata`` (and so ``msdata --version``)
# imports nothing but this file.
_LAZY = {
    "Stream": ("msdata.stream", "Stream"),
    "build_stream": ("msdata.stream", "build_stream"),
    "load": ("msdata.io", "load"),
    "load_stream": ("msdata.io", "load_stream"),
}
# every other name of __all__ is an error class of msdata.errors
_LAZY |= {name: ("msdata.errors", name) for name in __all__ if name not in _LAZY and name != "__version__"}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        mod, attr = _LAZY[name]
        return getattr(import_module(mod), attr)
    raise AttributeError(f"module 'msdata' has no attribute {name!r}")
