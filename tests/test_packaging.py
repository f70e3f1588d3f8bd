"""The wheel must ship every sub-package and the bundled sample session."""

from __future__ import annotations

import tomllib
from pathlib import Path

from msdata.runner import sample_session_path

ROOT = Path(__file__).resolve().parents[1]


def test_every_subpackage_is_listed_in_pyproject() -> None:
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {"msdata"} | {"msdata." + p.parent.name for p in (ROOT / "msdata").glob("*/__init__.py")}
    assert found | {"msdata.sample_data"} == listed


def test_the_sample_session_is_found() -> None:
    path = sample_session_path()
    assert (path / "session.toml").is_file()
    assert (path / "raw").is_dir()


def test_import_msdata_and_version_need_no_numpy() -> None:
    """``import msdata`` (and so ``msdata --version``) imports no NumPy; the names it exports load
    on first use."""
    import subprocess
    import sys

    code = (
        "import sys, msdata\n"
        "assert 'numpy' not in sys.modules, 'numpy imported'\n"
        "assert msdata.Stream.__name__ == 'Stream' and callable(msdata.build_stream)\n"
        "from msdata import Stream, build_stream, load\n"
        "print(msdata.__version__)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert res.returncode == 0, res.stderr
    res = subprocess.run(
        [sys.executable, "-X", "importtime", "-m", "msdata", "--version"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert res.returncode == 0 and res.stdout.strip() == msdata_version()
    imported = {line.split("|")[-1].strip() for line in res.stderr.splitlines()}
    assert not imported & {"numpy", "typer", "click"}  # the version needs no command-line library
    # the console script goes through the same entry point
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts["msdata"] == "msdata._entry:main"


def msdata_version() -> str:
    import msdata

    return msdata.__version__


def test_version_subcommand_and_other_commands_still_reach_the_cli() -> None:
    import subprocess
    import sys

    for args, expect in ((["version"], msdata_version()), (["--help"], "Usage")):
        res = subprocess.run(
            [sys.executable, "-m", "msdata", *args], capture_output=True, text=True, check=False
        )
        assert res.returncode == 0 and expect in res.stdout, res.stderr


def test_a_failing_warm_up_does_not_kill_the_fork_server(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """The fork server's warm-up only saves time: an error in it (numba unable to write its cache on a
    full disk) is ignored rather than raised, so the workers still start."""
    import msdata._warmup as warmup

    def full_disk(*args: object, **kwargs: object) -> None:
        raise OSError(27, "File too large")

    monkeypatch.setattr(warmup.svc, "simulate", full_disk)
    warmup.warm_up()  # returns: no exception reaches the fork server
    calls: list[int] = []
    monkeypatch.setattr(warmup, "_warm_up", lambda: calls.append(1))
    warmup.warm_up()
    assert calls == [1]


def test_the_command_skips_the_collectors_search_at_exit_after_every_other_exit_handler() -> None:
    """``msdata`` (not ``--version``) freezes the collector's objects at exit (gc.freeze), after the
    exit handlers registered later (multiprocessing's, logging's) ran: an exit handler registered before
    the command starts runs after it and sees every object frozen, and one registered by the command
    runs before it and sees none frozen. The command's output is complete."""
    import subprocess
    import sys

    code = (
        "import atexit, gc, sys\n"
        "atexit.register(lambda: print('after', gc.get_freeze_count() > 0, file=sys.stderr))\n"
        "sys.argv = ['msdata', 'inspect', '--help']\n"
        "import msdata._entry as e\n"
        "orig = e._no_collection_at_exit\n"
        "def hooked():\n"
        "    orig()\n"
        "    atexit.register(lambda: print('before', gc.get_freeze_count(), file=sys.stderr))\n"
        "e._no_collection_at_exit = hooked\n"
        "e.main()\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert res.returncode == 0 and "Usage" in res.stdout, res.stderr
    assert res.stderr.splitlines()[-2:] == ["before 0", "after True"], res.stderr
    # --version stays the fast path: nothing registered
    code = "import atexit, sys; sys.argv = ['msdata', '--version']; import msdata._entry as e; e.main()"
    probe = code + "; print(atexit._ncallbacks())"
    res = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=False)
    assert res.returncode == 0 and res.stdout.split()[-1] == "0", res.stdout + res.stderr
