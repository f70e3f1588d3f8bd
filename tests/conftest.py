"""Shared fixtures. ``realdata`` is the folder of third-party recordings in ``../shared/realdata``;
tests that use it skip when it is absent (a user's checkout has no ``../shared``)."""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")

ROOT = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("MSDATA_SHARED", ROOT.parent / "shared"))


@pytest.fixture(scope="session")
def realdata() -> Path:
    """Path of ``../shared/realdata`` (read-only; never copy from it). Skips when absent."""
    path = SHARED / "realdata"
    if not path.is_dir():
        pytest.skip(f"third-party recordings not available at {path}")
    return path


@pytest.fixture(scope="session")
def sample_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, object]:
    """``msdata run`` of the bundled sample (with reports, two workers), once per test session: the output
    folder and the :class:`msdata.runner.RunOutcome`. Tests only read it."""
    from msdata.runner import RunConfig, run_session

    out = tmp_path_factory.mktemp("sample-run") / "out"
    config = RunConfig(session=ROOT / "sample_data", out_dir=out, jobs=2, command_line=("msdata", "run"))
    return out, run_session(config)


@pytest.fixture(scope="session")
def sample_session() -> Path:
    """The bundled sample session folder (committed in ``sample_data/``)."""
    return ROOT / "sample_data"
