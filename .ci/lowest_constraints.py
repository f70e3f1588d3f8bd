"""Print pip constraints that pin every direct dependency of pyproject.toml (and of the extras named on
the command line) to the lowest version it admits: ``name>=X`` becomes ``name==X``. Used by .ci/run for
the lowest-versions environment (CONTRIBUTING.md, "Tests")."""

import re
import sys
import tomllib
from pathlib import Path

project = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())["project"]
requirements = list(project["dependencies"])
for extra in sys.argv[1:]:
    requirements += [r for r in project["optional-dependencies"][extra] if not r.startswith("msdata")]
for req in requirements:
    m = re.fullmatch(r"([A-Za-z0-9_.-]+)(\[[^\]]*\])?\s*>=\s*([^,;\s]+)", req.strip())
    if m is None:
        raise SystemExit(f"pyproject.toml: {req!r} has no plain lower bound (name>=X)")
    print(f"{m.group(1)}=={m.group(3)}")
