"""The registry of finding codes (msdata.findings): the docs agree with it, and the package spells
every code through it."""

from __future__ import annotations

import ast
import json
import re
from collections import Counter
from pathlib import Path

import pytest

from msdata.errors import Finding, ParameterError
from msdata.findings import Code, doc_table

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "msdata"
REGISTRY = PACKAGE / "findings.py"
CODES = {c.value for c in Code}

# Strings equal to a registered code that are not that code, each with how often it occurs in its
# module: a new bare code string in one of these modules changes the count and fails the test.
NOT_A_CODE: dict[tuple[str, str], tuple[int, str]] = {
    ("msdata/schema.py", "head_coverage"): (1, "the column HEAD_COVERAGE, named like the finding"),
    ("msdata/stream.py", "gap"): (1, 'the word of a message: _count(n, "gap") -> "3 gaps"'),
    ("msdata/pipeline/exposures.py", "gap"): (1, 'a value of the signals\' "phase" column'),
}


def _modules() -> list[Path]:
    return sorted(p for p in PACKAGE.rglob("*.py") if p != REGISTRY)


def _rel(path: Path) -> str:
    return path.relative_to(ROOT).as_posix()


def test_codes_are_registered_once_with_a_sentence_and_a_severity() -> None:
    assert len(Code.__members__) == len(Code), "an alias: two members with one code"
    for code in Code:
        assert code.name == code.value.upper(), code
        assert re.fullmatch(r"[a-z][a-z0-9_]*", code.value), code
        assert code.severities[0] == code.severity
        assert len(set(code.severities)) == len(code.severities), code
        assert code.meaning[0].isupper() and code.meaning.endswith("."), code
        assert ". " not in code.meaning, f"{code}: the meaning is one sentence"


def test_a_finding_takes_the_registered_severity_and_keeps_a_plain_string() -> None:
    f = Code.GAP_MASKED.finding("m", 3, "a.csv", drive="d1", stream="vehicle_imu")
    hand = Finding("warning", "gap_masked", "m", 3, "a.csv", "d1", "vehicle_imu")
    assert f == hand
    assert type(f.code) is str
    assert json.dumps(f.to_dict()) == json.dumps(hand.to_dict())
    assert Code.CLOCK_POOR.finding("m", severity="error").severity == "error"
    with pytest.raises(ParameterError, match=r"'gap_masked'.*expected warning, found 'info'"):
        Code.GAP_MASKED.finding("m", severity="info")
    assert type(Finding("info", Code.GAP, "m").code) is str  # a Code given directly is stored as its string


def test_instead_of_recodes_and_keeps_the_context() -> None:
    f = Code.TIME_ZONE_ASSUMED.finding("m", 2, "a.csv", drive="d1", role="driver")
    g = Code.TIME_ZONE_REQUIRED.instead_of(f, "n")
    assert (g.severity, g.code, g.message, g.count, g.source, g.drive, g.role) == (
        "critical",
        "time_zone_required",
        "n",
        2,
        "a.csv",
        "d1",
        "driver",
    )
    assert type(g.code) is str


def _section(doc: str) -> str:
    """The text of the section a registry ``doc`` names: ``docs/x.md §N`` (a numbered heading) or
    ``docs/x.md: Title`` (the heading that starts with it), up to the next heading of its level."""
    m = re.fullmatch(r"(docs/[\w.]+\.md)(?: §([\d.]+)|: (.+))", doc)
    assert m, f"unreadable doc reference {doc!r}"
    path, number, title = m.groups()
    lines = (ROOT / path).read_text(encoding="utf-8").splitlines()
    heads = [
        (i, len(h), t)
        for i, ln in enumerate(lines)
        if (hm := re.match(r"(#{2,4}) (.*)", ln))
        for h, t in [hm.groups()]
    ]
    for k, (i, level, text) in enumerate(heads):
        if (number and re.match(rf"{re.escape(number)}\.? ", text)) or (title and text.startswith(title)):
            end = next((j for j, lv, _ in heads[k + 1 :] if lv <= level), len(lines))
            return "\n".join(lines[i:end])
    raise AssertionError(f"{doc!r}: no such section")


def test_each_code_is_explained_in_its_section() -> None:
    missing = [c.value for c in Code if not re.search(rf"`{c.value}`|\b{c.value}\b", _section(c.doc))]
    assert not missing, f"codes their doc section does not mention: {missing}"


def test_session_md_section_7_table_is_the_registry() -> None:
    text = (ROOT / "docs" / "session.md").read_text(encoding="utf-8")
    m = re.search(r"<!-- findings table:[^\n]*-->\n(.*?)<!-- end of findings table -->", text, re.S)
    assert m, "docs/session.md §7 lost its findings table markers"
    assert m.start() > text.index("## 7.") and m.end() < text.index("## 8."), "the table belongs in §7"
    assert m.group(1) == doc_table(), (
        "docs/session.md §7's table differs from msdata.findings: regenerate it with "
        "python -c 'from msdata.findings import doc_table; print(doc_table(), end=\"\")'"
    )


def test_importers_md_table_agrees_with_the_registry() -> None:
    """The readers' table of docs/importers.md (longer meanings) names registered codes with their
    registered severities."""
    text = (ROOT / "docs" / "importers.md").read_text(encoding="utf-8")
    text = text[text.index("| finding code | severity | meaning |") :]
    text = text[: text.index("\n\n")]
    rows = re.findall(r"^\| (`[a-z_]+`(?:, `[a-z_]+`)*) \| ([^|]*) \|", text, re.M)
    assert len(rows) > 20
    for names, sev in rows:
        codes = [Code(n) for n in re.findall(r"`([a-z_]+)`", names)]
        default, _, also = sev.replace("*", "").partition(";")
        defaults = [s.strip() for s in default.split("/") if s.strip()]
        if defaults:
            assert [c.severity for c in codes] == (defaults * len(codes))[: len(codes)], names
            for word in re.findall(r"info|warning|error|critical", also):
                assert all(word in c.severities for c in codes), (names, word)


def _bare_codes() -> Counter[tuple[str, str]]:
    found: Counter[tuple[str, str]] = Counter()
    for path in _modules():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value in CODES:
                found[_rel(path), node.value] += 1
    return found


def test_no_bare_code_string_outside_the_registry() -> None:
    """A string constant equal to a registered code, anywhere in msdata/ but the registry, is a code
    spelled by hand (use ``Code.NAME``), unless NOT_A_CODE says what else it is."""
    found = _bare_codes()
    expected = Counter({k: n for k, (n, _) in NOT_A_CODE.items()})
    bare = {f"{path}: {code!r} ×{n}" for (path, code), n in (found - expected).items()}
    assert not bare, f"bare finding codes (use msdata.findings.Code): {sorted(bare)}"
    stale = dict(expected - found)
    assert not stale, f"NOT_A_CODE entries no longer in the code: {stale}"


def test_findings_are_created_through_the_registry() -> None:
    """No module but the registry calls ``Finding(...)`` with a code; ``Finding(**row)`` (a finding read
    back from the cache) is the one other use."""
    direct = []
    for path in _modules():
        if path.name == "errors.py" and path.parent == PACKAGE:
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if (
                isinstance(node, ast.Call)
                and getattr(node.func, "id", getattr(node.func, "attr", "")) == "Finding"
                and (node.args or any(k.arg is not None for k in node.keywords))
            ):
                direct.append(f"{_rel(path)}:{node.lineno}")
    assert not direct, f"findings created without msdata.findings.Code: {direct}"


def test_every_registered_code_is_raised_somewhere() -> None:
    """A code nothing raises is a stale entry of the registry (and of the docs' table)."""
    used = set()
    for path in _modules():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if (
                isinstance(node, ast.Attribute)
                and isinstance(node.value, ast.Name)
                and node.value.id == "Code"
            ):
                used.add(node.attr)
    assert sorted(set(Code.__members__) - used) == []
