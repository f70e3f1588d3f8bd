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


def test_the_run_resolves_one_drive_options_object() -> None:
    """Issue 24: the options are one typed object end to end. ``checked_options`` resolves the run's
    options once (the manifest's with --params / --rate-hz on top); the cache identity and the
    provenance's ``drive_options`` are its fields; an unknown set names the option it came from."""
    import dataclasses

    from msdata.errors import ParameterError
    from msdata.pipeline import DriveOptions, resolve_options
    from msdata.runner import RunConfig, checked_options
    from msdata.runner._plan import _identity
    from msdata.session import load_session

    root = Path(__file__).resolve().parents[1] / "sample_data"
    session = load_session(root)
    config = RunConfig(session=root, out_dir=root / "out", params=("wada2018",), rate_hz=50)
    opts = checked_options(config, session)
    assert isinstance(opts, DriveOptions)
    assert opts == resolve_options(session, params=("wada2018",), rate_hz=50.0)
    assert opts.params == ("wada2018",) and opts.rate_hz == 50.0 and isinstance(opts.rate_hz, float)
    assert _identity(opts)["options"] == dataclasses.asdict(opts)
    bad = dataclasses.replace(config, params=("wada2018x",))
    with pytest.raises(
        ParameterError, match=r"^--params: unknown SVC parameter set 'wada2018x' \(did you mean"
    ):
        checked_options(bad, session)


def test_analyse_drive_takes_a_drive_options_object_not_a_dict() -> None:
    """A dict of overrides where the options go is refused at once, saying what to pass instead."""
    from msdata.errors import ParameterError
    from msdata.pipeline import analyse_drive, resolve_options
    from msdata.pipeline.overview import overview_drive
    from msdata.session import load_session

    session = load_session(Path(__file__).resolve().parents[1] / "sample_data")
    for fn in (analyse_drive, overview_drive):
        with pytest.raises(ParameterError, match=r"options.*a DriveOptions.*resolve_options.*found a dict"):
            fn(session, "P01-mild", {"svc": False})  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match=r"unknown analysis option.*'svcs' \(did you mean 'svc'\?\)"):
        resolve_options(session, svcs=False)
