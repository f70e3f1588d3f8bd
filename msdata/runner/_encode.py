"""The bytes of the run's Parquet files, encoded where the frames are made: the drives' and the
exposures' tasks encode their signal files in the workers (:func:`encode_signals`, :func:`encode_frame`),
and the main process only writes and hashes them (:func:`msdata.runner._gather.write_signals`)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from pathlib import Path

    import pandas as pd

    from msdata.pipeline import DriveResult
    from msdata.schema import OutputLayout

SignalKey = tuple[Any, ...]  # ("run", run number, role) or ("drive", role)


def encode_frame(df: pd.DataFrame) -> bytes:
    """A frame as the bytes of its Parquet file (every Parquet output of a run is written from these)."""
    return df.to_parquet(None, index=False)


def signal_frames(res: DriveResult) -> list[tuple[SignalKey, pd.DataFrame]]:
    """A drive's signals, each with its key (built here only): ``("run", n, role)`` per run and role,
    ``("drive", role)`` over the whole drive."""
    runs: list[tuple[SignalKey, pd.DataFrame]] = [
        (("run", n, role), sig) for (n, role), sig in res.signals.items()
    ]
    return runs + [(("drive", role), sig) for role, sig in res.drive_signals.items()]


def signal_path(layout: OutputLayout, drive: str, key: SignalKey) -> Path:
    """The file of the drive's signal ``key`` (:func:`signal_frames`)."""
    kind, *rest = key
    return layout.run_signals(drive, *rest) if kind == "run" else layout.drive_signals(drive, *rest)


def encode_signals(res: DriveResult) -> dict[SignalKey, bytes]:
    """The bytes of a drive's signal files, by signal key (:func:`signal_frames`)."""
    return {key: encode_frame(sig) for key, sig in signal_frames(res)}
