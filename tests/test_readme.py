"""The README's promises: two Quick start commands, and a manifest example that validates."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

from sessions import make_session

from msdata.runner import sample_session_path
from msdata.session import load_session

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def test_quick_start_has_exactly_two_commands() -> None:
    m = re.search(r"^#+\s*quick\s*start.*?$(.*?)^```[a-z]*\n(.*?)^```", README, re.I | re.M | re.S)
    assert m is not None
    lines = [ln for ln in m.group(2).splitlines() if ln.strip() and not ln.strip().startswith("#")]
    assert lines == ["pip install . && msdata run", "pip install -e '.[test]' && pytest"]


def test_readme_manifest_example_validates(tmp_path: Path) -> None:
    block = re.search(r"```toml\n(.*?)```", README, re.S)
    assert block is not None
    (tmp_path / "session.toml").write_text(block.group(1), encoding="utf-8")
    sample = sample_session_path()
    for drive in ("P01-mild", "P02-mild"):
        shutil.copytree(sample / "raw" / drive, tmp_path / "raw" / drive)
    session = load_session(tmp_path)
    assert list(session.drives) == ["P01-mild", "P02-mild"]
    assert session.drives["P02-mild"].segmentation.method == "windows"
    assert set(session.participants) == {"P01", "P02"}


def _synopsis() -> dict[str, str]:
    """``command path → synopsis line`` from the README's "Every command" block."""
    m = re.search(r"^## Every command\n+```\n(.*?)```", README, re.M | re.S)
    assert m is not None
    out = {}
    for line in m.group(1).splitlines():
        words = line.split()
        path = [w for w in words[1:3] if re.fullmatch(r"[a-z]+", w)]
        out[" ".join(path) or words[1]] = line
    return out


def _commands() -> dict[str, object]:
    import typer

    from msdata.cli import _register, app

    _register()
    root = typer.main.get_command(app)
    cmds: dict[str, object] = {}
    for name, cmd in root.commands.items():  # type: ignore[attr-defined]
        if hasattr(cmd, "commands"):  # a group: simulate
            cmds.update({f"{name} {sub}": c for sub, c in cmd.commands.items()})
        else:
            cmds[name] = cmd
    return cmds


def test_readme_synopsis_lists_every_command_and_option() -> None:
    synopsis = _synopsis()
    commands = _commands()
    assert set(commands) <= set(synopsis), sorted(set(commands) - set(synopsis))
    assert "--version" in synopsis  # msdata --version
    for name, cmd in commands.items():
        line = synopsis[name]
        shown = set(re.findall(r"--[a-z][a-z0-9-]*", line))
        names: set[str] = set()
        for p in cmd.params:  # type: ignore[attr-defined]
            if p.param_type_name != "option" or "--help" in p.opts:
                continue
            longs = [o for o in (*p.opts, *p.secondary_opts) if o.startswith("--")]
            assert shown & set(longs), f"msdata {name}: {longs} missing from the README synopsis"
            names.update(longs)
        assert shown <= names, f"msdata {name}: the README shows {sorted(shown - names)}, which --help lacks"


def test_readme_params_form_is_accepted(tmp_path: Path) -> None:
    """``--params SET[,SET...]`` as the synopsis shows it, and the option repeated, give the same run."""
    from typer.testing import CliRunner

    from msdata.cli import _register, app

    _register()
    session = make_session(tmp_path / "s", ["P01-mild"])
    runner = CliRunner()
    for k, args in enumerate((["--params", "wada2018,inoue2023"], ["-p", "wada2018", "-p", "inoue2023"])):
        out = tmp_path / f"o{k}"
        res = runner.invoke(app, ["run", str(session), "--no-reports", "-q", "--out", str(out), *args])
        assert res.exit_code in (0, 1), res.output
        prov = (out / "provenance.json").read_text(encoding="utf-8")
        assert '"wada2018",\n      "inoue2023"' in prov


def test_help_has_no_markup() -> None:
    from typer.testing import CliRunner

    from msdata.cli import app

    for name in [*_commands(), ""]:
        res = CliRunner().invoke(app, [*name.split(), "--help"], env={"COLUMNS": "100"})
        assert res.exit_code == 0
        assert "``" not in res.output and ":mod:" not in res.output and ":func:" not in res.output
    res = CliRunner().invoke(app, ["run", "--help"], env={"COLUMNS": "100"})
    assert "msdata[dask]" in res.output


def test_every_command_listing_says_what_the_command_does() -> None:
    """``msdata --help`` and every group's ``--help`` list each command with a sentence, not a fragment
    (click cuts a docstring's first sentence at its first period: "Fig. 5: …" became "Fig.")."""
    import re

    from typer.testing import CliRunner

    from msdata.cli import app

    groups = ["", *sorted({name.split()[0] for name in _commands() if " " in name})]
    for group in groups:
        res = CliRunner().invoke(app, [*group.split(), "--help"], env={"COLUMNS": "200"})
        assert res.exit_code == 0
        listing = res.output.split("Commands:", 1)[1]
        rows = [m.groups() for m in re.finditer(r"^\s+([a-z][\w-]*)\s{2,}(.+)$", listing, re.M)]
        assert rows, res.output
        for name, text in rows:
            assert len(text.split()) >= 4, f"msdata {group} --help: {name!r} says only {text!r}"


def test_version_option() -> None:
    from typer.testing import CliRunner

    import msdata
    from msdata.cli import app

    res = CliRunner().invoke(app, ["--version"])
    assert res.exit_code == 0 and res.output.strip() == msdata.__version__
