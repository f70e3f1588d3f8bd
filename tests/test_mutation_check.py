"""The mutation check (``pipelines/mutation_check.py``) can run: every mutation's text to change occurs
exactly once in today's source and every test named for it exists, so a refactoring that moves a target
breaks the suite here at once (the mutations themselves run only in the script, minutes long)."""

from __future__ import annotations

import ast
from pathlib import Path
from typing import Any

import pytest
from scripts import load_script

ROOT = Path(__file__).resolve().parents[1]


mc = load_script("mutation_check")
MUTATIONS = mc.MUTATIONS


def _top_level_names(path: Path) -> set[str]:
    """Functions and classes defined at the top of a Python file (read with ast, not imported)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    kinds = (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)
    return {node.name for node in tree.body if isinstance(node, kinds)}


def test_at_least_fifteen_distinct_mutations() -> None:
    names = [m.name for m in MUTATIONS]
    assert len(names) >= 15
    assert len(set(names)) == len(names)


@pytest.mark.parametrize("m", MUTATIONS, ids=[m.name for m in MUTATIONS])
def test_the_target_occurs_exactly_once_and_the_mutant_parses(m: Any) -> None:
    path = ROOT / "msdata" / m.file
    assert path.is_file(), f"{m.name}: msdata/{m.file} not found"
    text = path.read_text(encoding="utf-8")
    assert text.count(m.old) == 1, (
        f"{m.name}: the text to change occurs {text.count(m.old)} times in {m.file}"
    )
    assert m.new != m.old
    ast.parse(text.replace(m.old, m.new))  # a mutant that does not even parse would be killed for nothing


@pytest.mark.parametrize("m", MUTATIONS, ids=[m.name for m in MUTATIONS])
def test_every_named_test_exists(m: Any) -> None:
    assert m.tests, m.name
    for node in m.tests:
        file, _, rest = node.partition("::")
        path = ROOT / file
        assert path.is_file() and path.name.startswith("test_"), f"{m.name}: {file} not found"
        if rest:
            name = rest.split("::")[0].split("[")[0]
            assert name in _top_level_names(path), f"{m.name}: {name} not found in {file}"


def test_problems_lists_every_broken_mutation_with_its_file() -> None:
    good = MUTATIONS[0]
    broken = (
        good,
        mc.Mutation("gone", "metrics.py", "this text is nowhere", "x", ("tests/test_metrics.py",)),
        mc.Mutation("twice", "metrics.py", "return", "yield", ("tests/test_metrics.py",)),
        mc.Mutation("no file", "nowhere.py", "a", "b", ("tests/test_metrics.py",)),
        mc.Mutation("no test", good.file, good.old, good.new, ("tests/test_metrics.py::test_absent",)),
        mc.Mutation("no test file", good.file, good.old, good.new, ("tests/test_absent.py",)),
    )
    found = mc.problems(broken, ROOT)
    assert mc.problems(MUTATIONS, ROOT) == []
    expected = {
        "gone": "occurs 0 times in msdata/metrics.py",
        "twice": "in msdata/metrics.py",
        "no file": "msdata/nowhere.py not found",
        "no test": "test_absent not found in tests/test_metrics.py",
        "no test file": "tests/test_absent.py not found",
    }
    assert len(found) == len(expected)
    for name, words in expected.items():
        assert any(f"'{name}'" in line and words in line for line in found), (name, found)


def test_the_script_stops_before_running_when_a_target_is_missing(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    stale = (
        mc.Mutation("stale one", "metrics.py", "no such line", "x", ("tests/test_metrics.py",)),
        mc.Mutation("stale two", "frames.py", "nor this one", "y", ("tests/test_frames.py",)),
    )
    monkeypatch.setattr(mc, "MUTATIONS", stale)
    monkeypatch.setattr(mc, "_run", lambda *a: pytest.fail("a mutation ran despite the problems"))
    assert mc.main([]) == 2
    err = capsys.readouterr().err
    assert "'stale one'" in err and "msdata/metrics.py" in err
    assert "'stale two'" in err and "msdata/frames.py" in err
