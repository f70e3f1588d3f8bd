"""The analysis scripts of ``pipelines/`` loaded as modules, for the tests that call their functions."""

from __future__ import annotations

import importlib.util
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
