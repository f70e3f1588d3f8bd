"""``msdata.schema`` owns the output tables' column names and the comparison family names (issue 14):
the modules that build and read the tables use its constants and never spell a name themselves."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from msdata import schema

PACKAGE = Path(schema.__file__).resolve().parent

CONSUMERS = (
    "metrics.py",
    "pipeline",
    "stats",
    "report",
    "runner",
    "cli",
    "simulate/study.py",
    "ratings.py",
)
"""The modules (files or folders below ``msdata/``) that must not spell a column or family name."""

IDENTITY = {
    *schema.METRIC_ID_COLUMNS,
    *schema.DRIVE_ID_COLUMNS,
    *schema.EXPOSURE_ID_COLUMNS,
    *("n_runs", "start_utc"),
    # identity, bookkeeping and time words of the tables: plain words, spelled out everywhere
    *("line", "phase", "note", "params", "free", "success", "drives", "stream", "file", "sensor"),
    *("method", "mounting", "signal", "severity", "code", "message", "count", "source"),
    *("t_s", "time_s", "clock_time", "start_s", "end_s", "duration_s", "rest_s", "offset_s"),
}
"""Names in the column tuples that are not value columns and have no constant."""

TUPLES = (
    schema.METRIC_COLUMNS,
    schema.DRIVE_COLUMNS,
    schema.EXPOSURE_COLUMNS,
    schema.RUN_COLUMNS,
    schema.RATING_COLUMNS,
    schema.MISC_FIT_ID_COLUMNS,
    schema.SIGNAL_COLUMNS,
    schema.OVERVIEW_COLUMNS,
    schema.ALIGNMENT_COLUMNS,
    schema.FINDING_COLUMNS,
    schema.FAMILIES,
    schema.MISC_FAMILIES,
)


def _constants() -> dict[str, str]:
    """Value → name of schema's string constants (``RMS_HEAD_ROLL_DEG = "rms_head_roll_deg"``)."""
    out = {}
    for name in schema.__all__:
        value = getattr(schema, name)
        if name.isupper() and isinstance(value, str):
            out[value] = name
    return out


CONSTANTS = _constants()
NAMES = {c for t in TUPLES for c in t} - IDENTITY


def test_every_value_column_and_family_has_a_constant() -> None:
    missing = sorted(NAMES - set(CONSTANTS))
    assert not missing, f"add constants to msdata.schema for {missing}"
    assert all(CONSTANTS[v] == v.upper() for v in CONSTANTS), "a constant is named as its value, upper case"
    assert not (set(CONSTANTS) & IDENTITY), "identity words have no constant"


def test_the_tuples_are_built_from_the_constants() -> None:
    """Inside msdata/schema.py each name is spelled once: in its constant's definition."""
    tree = ast.parse((PACKAGE / "schema.py").read_text(encoding="utf-8"))
    spelled: dict[str, list[int]] = {}
    for node in _code_strings(tree):
        if node.value in CONSTANTS:
            spelled.setdefault(node.value, []).append(node.lineno)
    assert {v: ls for v, ls in spelled.items() if len(ls) != 1} == {}


def _files() -> list[Path]:
    out = []
    for entry in CONSUMERS:
        path = PACKAGE / entry
        out += sorted(path.rglob("*.py")) if path.is_dir() else [path]
    return out


def _docstrings(tree: ast.AST) -> set[int]:
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef):
            first = node.body[0] if node.body else None
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant):
                out.add(id(first.value))
    return out


def _exempt(tree: ast.AST) -> set[int]:
    """Strings that are not column names: docstrings, ``__all__`` (function names) and finding codes
    (``Finding(severity, code, ...)``: their own vocabulary, ``head_coverage`` is also a code)."""
    out = _docstrings(tree)
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == "__all__" for t in node.targets
        ):
            out |= {id(n) for n in ast.walk(node.value)}
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "Finding":
            out |= {id(a) for a in node.args[:2]}
            out |= {id(k.value) for k in node.keywords if k.arg == "code"}
    return out


def _code_strings(tree: ast.AST) -> list[ast.Constant]:
    skip = _exempt(tree)
    return [
        n
        for n in ast.walk(tree)
        if isinstance(n, ast.Constant) and isinstance(n.value, str) and id(n) not in skip
    ]


def _row_keywords(tree: ast.AST) -> list[ast.keyword]:
    """Keyword arguments that spell a column as an identifier: ``dict(head_coverage=...)``,
    ``row.update(peak_count=...)``, ``frame.assign(t_run_s=...)``."""
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            f = node.func
            rowish = (isinstance(f, ast.Name) and f.id == "dict") or (
                isinstance(f, ast.Attribute) and f.attr in {"update", "assign"}
            )
            if rowish:
                out += [k for k in node.keywords if k.arg is not None]
    return out


def spelled_names(tree: ast.AST, where: str) -> list[str]:
    """``where:line: 'name' (use msdata.schema.NAME)`` for every column or family name spelled out."""
    names = NAMES | set(CONSTANTS)
    found = [(n.lineno, n.value) for n in _code_strings(tree) if n.value in names]
    found += [(k.lineno, str(k.arg)) for k in _row_keywords(tree) if k.arg in names]
    return [f"{where}:{line}: {v!r} (use msdata.schema.{v.upper()})" for line, v in sorted(found)]


def test_consumers_use_the_schema_constants() -> None:
    files = _files()
    assert len(files) > 20, "the consumer modules were not found"
    hits = []
    for path in files:
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        hits += spelled_names(tree, path.relative_to(PACKAGE.parent).as_posix())
    assert not hits, "column or family names spelled out instead of msdata.schema constants:\n" + "\n".join(
        hits
    )


@pytest.mark.parametrize(
    ("source", "expected"),
    [
        ('x = row["rms_head_roll_deg"]\n', ["rms_head_roll_deg"]),
        ("row.update(head_coverage=0.0, run=1)\n", ["head_coverage"]),
        ("f\"{x['rmse_misc']:.2f}\"\n", ["rmse_misc"]),
        ('family = "msi_by_role"\n', ["msi_by_role"]),
        ('def f():\n    """rms_head_roll_deg in a docstring."""\n', []),
        ('__all__ = ["head_roll_zero"]\nFinding("error", "head_coverage", "m")\n', []),
        ('x = row["run"], row["t_s"]\n', []),
    ],
)
def test_the_scan_finds_spelled_names(source: str, expected: list[str]) -> None:
    hits = spelled_names(ast.parse(source), "probe.py")
    assert [h.split(" ")[1].strip("'") for h in hits] == expected
