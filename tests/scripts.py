"""The analysis scripts of ``pipelines/`` loaded as modules, for the tests that call their functions;
and Python snippets run in a fresh interpreter (:func:`python_words`)."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path
from types import ModuleType

PIPELINES = Path(__file__).resolve().parents[1] / "pipelines"


def load_script(name: str) -> ModuleType:
    """``pipelines/<name>.py`` as the module ``name`` (registered in ``sys.modules``: its dataclasses
    look their module up)."""
    spec = importlib.util.spec_from_file_location(name, PIPELINES / f"{name}.py")
    assert spec is not None and spec.loader is not None, f"no script {name!r} in {PIPELINES}"
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


def python_words(code: str, timeout_s: float = 60, env: dict[str, str] | None = None) -> list[str]:
    """``python -c code`` in a fresh interpreter (for process-wide state: the fork server, signal
    handlers, threads that would hold the exit); the words it printed. It must exit 0 within
    ``timeout_s`` (a hang raises ``subprocess.TimeoutExpired``)."""
    res = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=timeout_s, check=False, env=env
    )
    assert res.returncode == 0, (res.stdout, res.stderr)
    return res.stdout.split()
