"""Every option checked before the output folder is touched (issue 26, item 4, for the numeric analysis
options): exit 2 naming the option, its value and the range; an earlier output stays as it was."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from msdata.cli import _register, app


@pytest.mark.parametrize("value", ["-5", "0", "nan", "inf", "1e9"])
def test_a_bad_rate_exits_2_and_touches_nothing(tmp_path: Path, value: str) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / ".msdata-output").write_text("msdata 0.0.0\n", encoding="utf-8")  # an earlier output folder
    (out / "metrics.csv").write_text("earlier\n", encoding="utf-8")
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    _register()
    res = CliRunner().invoke(app, ["run", "--out", str(out), "--no-reports", "--rate-hz", value])
    assert res.exit_code == 2, res.output
    assert "rate_hz (--rate-hz)" in res.output and "≤ 1000 Hz" in res.output
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_a_bad_manifest_rest_is_refused_before_the_run(tmp_path: Path) -> None:
    from msdata.errors import ParameterError
    from msdata.pipeline import resolve_options
    from msdata.session import load_session

    session = load_session(Path(__file__).resolve().parents[1] / "sample_data")
    with pytest.raises(ParameterError, match=r"msi_rest_s.*between 0 and 86400 s.*10000000.0"):
        resolve_options(session, msi_rest_s=1e7)
    assert resolve_options(session, slalom_taper_s=float("inf")).slalom_taper_s == float("inf")
