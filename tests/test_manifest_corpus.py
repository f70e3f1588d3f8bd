"""A subset of the broken-manifest corpus (``tests/manifest_corpus.py``): what holds of every outcome.

The full corpus (≈ 19 000 manifests) is compared by hand before and after a change of
:mod:`msdata.session` (the module's docstring says how); here every 95th case runs, and each outcome is
checked for what does not depend on the code that produced it: no crash, every error names the
manifest file and where in it, the problem count in the heading is the number of problems listed, and
a mutated key is named in the text.
"""

from __future__ import annotations

import re
from pathlib import Path

import manifest_corpus as corpus
import pytest

EVERY = 95

WHERE = re.compile(
    r"^(top level|\[session\]|\[analysis\]|sensors\[\d+\]|sensor '.+?'|participants\[\d+\]|participant '.+?'"
    r"|drives\[\d+\]|drive '.+?')(, .+?)?: \S"
)
"""Where a problem is: a table of the manifest, an entry by index or id, then the key path within it."""


@pytest.fixture(scope="module")
def outcomes(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    return corpus.run(EVERY, tmp_path_factory.mktemp("corpus"))


def _problems(text: str) -> list[str]:
    return [line[4:] for line in text.splitlines() if line.startswith("  - ")]


def test_the_subset_covers_every_base_and_both_outcomes(outcomes: dict[str, str]) -> None:
    assert len(outcomes) >= 190
    bases = {name.split(":", 1)[0] for name in outcomes}
    assert bases >= {*corpus.BASES}
    kinds = {v.split(None, 1)[0] for v in outcomes.values()}
    assert {"ok", "error"} <= kinds


def test_no_manifest_crashes_the_loader(outcomes: dict[str, str]) -> None:
    crashes = {k: v for k, v in outcomes.items() if v.startswith("crash")}
    assert crashes == {}


def test_every_error_names_the_manifest_file(outcomes: dict[str, str]) -> None:
    for name, text in outcomes.items():
        if text.startswith("error"):
            heading = text.split("\n")[1]
            assert heading.startswith("<ROOT>/session.toml: "), (name, heading)


def test_every_problem_says_where_it_is(outcomes: dict[str, str]) -> None:
    for name, text in outcomes.items():
        for problem in _problems(text):
            assert WHERE.match(problem), (name, problem)


def test_the_heading_counts_the_problems(outcomes: dict[str, str]) -> None:
    for name, text in outcomes.items():
        m = re.search(r"invalid session manifest \((\d+) problems?\)", text)
        if m:
            assert int(m.group(1)) == len(_problems(text)), name


def test_a_key_given_a_wrong_type_is_named(outcomes: dict[str, str]) -> None:
    """A key of a table replaced by a value of another type: its name is in the text (when the key is
    not an id, whose wrong value is reported where the id is used)."""
    checked = 0
    for name, text in outcomes.items():
        m = re.fullmatch(r"[a-z]+:(.*)\.([a-z_]+):=(str|int|bool|table|empty_list|date)", name)
        if not (m and text.startswith("error")) or m.group(2) in ("id", "driver", "passenger", "sensor"):
            continue
        assert m.group(2) in text, (name, text)
        checked += 1
    assert checked >= 10


def test_the_outcome_of_a_case_is_reproducible(tmp_path: Path) -> None:
    corpus.build_fixture(tmp_path)
    picked = [c for n, c in enumerate(corpus.cases()) if n % 997 == 0]
    first = [corpus.outcome(c, tmp_path) for c in picked]
    assert [corpus.outcome(c, tmp_path) for c in picked] == first
