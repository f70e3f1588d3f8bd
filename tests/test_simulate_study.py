"""The paper's simulation study (Figs. 5 and 6), short versions: qualitative results of the paper
(Section 3) and consistency between the two figures; output files and the CLI."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from msdata.errors import ParameterError
from msdata.simulate import find_min_amplitude, simulate_fig5, simulate_fig6, write_fig5, write_fig6

SHORT = {"slalom_s": 240.0, "stop_s": 900.0}  # pulse response of (τ_I s + 1)⁻² peaks ≈ 850 s


@pytest.fixture(scope="module")
def fig5():
    return simulate_fig5(**SHORT)


@pytest.fixture(scope="module")
def fig6():
    return simulate_fig6([-20.0, -10.0, 0.0, 10.0, 15.0, 20.0, 30.0, 40.0], **SHORT)


def test_fig5_ordering_and_peak_after_stop(fig5):
    s = fig5.summary.set_index("condition")
    assert list(s.index) == ["compliant", "vertical", "resistant", "gia"]
    # the paper: GIA lowest, resistant below compliant and vertical
    assert s.loc["gia", "msi_peak_pct"] < s.loc["resistant", "msi_peak_pct"]
    assert s.loc["resistant", "msi_peak_pct"] < s.loc["vertical", "msi_peak_pct"]
    assert s.loc["resistant", "msi_peak_pct"] < s.loc["compliant", "msi_peak_pct"]
    # the MSI peaks after the motion stops (τ_I = 12 min), then decays
    assert (s["peak_time_s"] > SHORT["slalom_s"]).all()
    assert (s["msi_end_pct"] < s["msi_peak_pct"]).all()
    assert (s["msi_end_slalom_pct"] < s["msi_peak_pct"]).all()
    # and rises during the slalom
    tc = fig5.time_course
    for _cond, g in tc[tc["phase"] == "slalom"].groupby("condition"):
        m = g["msi_pct"].to_numpy()
        assert m[0] == 0.0
        assert np.all(np.diff(m[10:]) > 0)
    assert set(tc["phase"]) == {"slalom", "stopped"}
    assert tc["t_s"].max() == pytest.approx(SHORT["slalom_s"] + SHORT["stop_s"], abs=1.0)


def test_fig5_head_roll_amplitudes_match_the_paper(fig5):
    s = fig5.summary.set_index("condition")
    # the paper (Sec. 3.2): compliant / vertical / resistant ≈ −2 / 0 / +2 deg, GIA ≈ 20 deg
    assert s.loc["compliant", "head_roll_amplitude_deg"] == pytest.approx(2.0, abs=0.5)
    assert s.loc["vertical", "head_roll_amplitude_deg"] == 0.0
    assert s.loc["gia", "head_roll_amplitude_deg"] == pytest.approx(20.0, abs=3.0)


def test_fig6_minimum_is_clearly_centripetal(fig6):
    grid, refined = find_min_amplitude(fig6)
    assert 10.0 <= grid <= 30.0
    assert 5.0 < refined < 35.0
    msi = fig6.set_index("amplitude_deg")["msi_peak_pct"]
    # tilting toward the centre helps, tilting outward (like a passive passenger) hurts
    assert msi[-20.0] > msi[-10.0] > msi[0.0] > msi[10.0]
    assert msi[40.0] > msi[30.0] > msi[20.0]
    assert (fig6["peak_time_s"] > SHORT["slalom_s"]).all()


def test_fig6_reproduces_fig5_conditions(fig5, fig6):
    s = fig5.summary.set_index("condition")
    assert fig6.set_index("amplitude_deg").loc[0.0, "msi_peak_pct"] == pytest.approx(
        s.loc["vertical", "msi_peak_pct"]
    )
    gia_amp = float(fig6["gia_amplitude_deg"].iloc[0])
    assert gia_amp == pytest.approx(s.loc["gia", "head_roll_amplitude_deg"])
    at_gia = simulate_fig6([gia_amp], **SHORT)
    assert at_gia["msi_peak_pct"].iloc[0] == pytest.approx(s.loc["gia", "msi_peak_pct"], rel=1e-6)


def test_find_min_amplitude_parabola():
    a = np.arange(-10.0, 41.0, 5.0)
    df = pd.DataFrame({"amplitude_deg": a, "msi_peak_pct": (a - 17.0) ** 2 + 1.0})
    assert find_min_amplitude(df) == (15.0, pytest.approx(17.0))
    edge = pd.DataFrame({"amplitude_deg": [0.0, 1.0], "msi_peak_pct": [1.0, 2.0]})
    assert find_min_amplitude(edge) == (0.0, 0.0)


def test_outputs_written(fig5, fig6, tmp_path):
    from pypdf import PdfReader

    p5 = write_fig5(fig5, tmp_path)
    p6 = write_fig6(fig6, tmp_path, fig5_summary=fig5.summary)
    for paths in (p5, p6):
        assert paths["png"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        reader = PdfReader(paths["pdf"])
        assert len(reader.pages) == 1
    text5 = PdfReader(p5["pdf"]).pages[0].extract_text()
    assert "MSI" in text5
    assert "time [min]" in text5
    text6 = PdfReader(p6["pdf"]).pages[0].extract_text()
    assert "centripetal" in text6
    tc = pd.read_csv(p5["csv"])
    assert list(tc.columns) == ["condition", "t_s", "msi_pct", "phase"]
    assert len(tc) == len(fig5.time_course)
    summ = pd.read_csv(p5["summary_csv"])
    assert summ["msi_peak_pct"].to_numpy() == pytest.approx(fig5.summary["msi_peak_pct"].to_numpy(), rel=1e-5)
    sw = pd.read_csv(p6["csv"])
    assert sw["amplitude_deg"].tolist() == fig6["amplitude_deg"].tolist()
    assert not list(tmp_path.glob(".*tmp*"))  # atomic writes leave no temporary files


def test_bad_study_options():
    with pytest.raises(ParameterError, match="stop_s"):
        simulate_fig5(slalom_s=60.0, stop_s=-1.0)
    with pytest.raises(ParameterError, match="amplitudes_deg"):
        simulate_fig6([], slalom_s=60.0, stop_s=10.0)
    with pytest.raises(ParameterError, match="output_step_s"):
        simulate_fig5(slalom_s=60.0, stop_s=10.0, output_step_s=0.0)


# ------------------------------------------------------------------------------------------ CLI


@pytest.fixture(scope="module")
def cli():
    from typer.testing import CliRunner

    from msdata.cli import _register, app

    _register()
    return CliRunner(), app


def test_cli_slalom_json(cli):
    runner, app = cli
    res = runner.invoke(app, ["simulate", "slalom", "--json", "--slalom-s", "120", "--stop-s", "300"])
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout)
    assert set(data) == {"compliant", "vertical", "resistant", "gia"}
    for v in data.values():
        assert v["peak_msi"] > 0
        assert 120 < v["peak_time_s"] <= 420
    assert data["gia"]["peak_msi"] < data["resistant"]["peak_msi"] < data["vertical"]["peak_msi"]


def test_cli_sweep_json_and_out(cli, tmp_path):
    runner, app = cli
    args = ["simulate", "sweep", "--json", "--slalom-s", "120", "--stop-s", "300"]
    args += ["--min-deg", "-10", "--max-deg", "40", "--step-deg", "10", "--out", str(tmp_path)]
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout)
    assert [a for a, _ in data["sweep"]] == [-10.0, 0.0, 10.0, 20.0, 30.0, 40.0]
    peaks = dict(data["sweep"])
    assert data["min_amplitude_deg"] == min(peaks, key=peaks.__getitem__)
    assert data["min_amplitude_deg"] > 0
    assert {p.name for p in tmp_path.iterdir()} == {
        "fig6_head_roll_sweep.png",
        "fig6_head_roll_sweep.pdf",
        "fig6_head_roll_sweep.csv",
    }


def test_cli_bad_options(cli):
    runner, app = cli
    res = runner.invoke(app, ["simulate", "sweep", "--step-deg", "0"])
    assert res.exit_code == 2
    assert "--step-deg" in res.output
    res = runner.invoke(app, ["simulate", "slalom", "--params", "nonexistent", "--slalom-s", "60"])
    assert res.exit_code == 2
    assert "nonexistent" in res.output


# ------------------------------------------------------------------------------------------ MISC sets
def test_the_study_runs_a_misc_set_and_says_it_is_misc() -> None:
    """``params="inoue2025_misc"`` was refused (keep='msi' names the wrong output); its tables carry the
    MISC columns, equal to the model run directly on the same head inputs."""
    from msdata.simulate import MISC_OUTPUT, simulate_head_condition, simulate_study_vehicle
    from msdata.svc import simulate as svc_simulate

    short = {"slalom_s": 60.0, "stop_s": 30.0}
    res = simulate_fig5(params="inoue2025_misc", conditions=("vertical",), output_step_s=None, **short)
    assert res.output == MISC_OUTPUT
    assert {"misc", "t_s"} <= set(res.time_course.columns) and "msi_pct" not in res.time_course.columns
    motion = simulate_study_vehicle(**{"slalom_s": 60.0})
    head = simulate_head_condition(motion, "vertical")
    n_stop = round(30.0 / (motion.t[1] - motion.t[0]))
    omega = np.vstack([head.omega, np.zeros((n_stop, 3))])
    f = np.vstack([head.f, np.tile([0.0, 0.0, 9.81], (n_stop, 1))])  # the study rests at its g, 9.81
    t = np.arange(len(f)) * (motion.t[1] - motion.t[0])
    direct = svc_simulate(t, omega, f, params="inoue2025_misc", g0="upright").misc
    np.testing.assert_allclose(res.time_course["misc"], direct, rtol=1e-12, atol=0)
    row = res.summary.iloc[0]
    assert row["misc_peak"] == pytest.approx(float(direct.max()), rel=1e-12)
    assert row["misc_end"] == pytest.approx(float(direct[-1]), rel=1e-12)
    sweep = simulate_fig6([-10.0, 0.0, 10.0], params="inoue2025_misc", **short)
    assert "misc_peak" in sweep.columns and find_min_amplitude(sweep)[0] in (-10.0, 0.0, 10.0)


def test_cli_simulates_a_misc_set(cli, tmp_path):
    runner, app = cli
    args = ["simulate", "slalom", "--params", "inoue2025_misc", "--slalom-s", "60", "--stop-s", "30"]
    res = runner.invoke(app, [*args, "--json", "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout)
    assert all(v["peak_misc"] > 0 and "peak_msi" not in v for v in data.values())
    assert (tmp_path / "fig5_slalom_misc.png").is_file()
    text = runner.invoke(app, args).stdout
    assert "peak MISC 0–10" in text and "MSI" not in text
