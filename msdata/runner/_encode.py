"""The bytes of the run's Parquet files, encoded where the frames are made: the drives' and the
exposures' tasks encode their signal files in the workers (:func:`encode_signals`, :func:`encode_frame`),
and the main process only writes and hashes them (:func:`msdata.runner._gather.write_signals`)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import pandas as pd

    from msdata.pipeline import DriveResult

SignalKey = tuple[Any, ...]  # ("run", run number, role) or ("drive", role)


def encode_frame(df: pd.DataFrame) -> bytes:
    """A frame as the bytes of its Parquet file (every Parquet output of a run is written from these)."""
    return df.to_parquet(None, index=False)


def encode_signals(res: DriveResult) -> dict[SignalKey, bytes]:
    """The bytes of a drive's signal files, by signal (``("run", n, role)``, ``("drive", role)``)."""
    out = {("run", n, role): encode_frame(sig) for (n, role), sig in res.signals.items()}
    return out | {("drive", role): encode_frame(sig) for role, sig in res.drive_signals.items()}
