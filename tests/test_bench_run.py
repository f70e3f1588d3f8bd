"""The paired mode of ``pipelines/bench_run.py`` (``--against REV``): the order of each round's pair,
the summary of the pairs, and that a tree whose code cannot be imported stops the benchmark with a clear
message and leaves no git worktree behind (with a tiny fake repository; nothing is timed here)."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest
from scripts import load_script

br = load_script("bench_run")


def test_pair_order_alternates_which_code_runs_first() -> None:
    assert br.pair_orders(4) == [("new", "old"), ("old", "new"), ("new", "old"), ("old", "new")]
    assert br.pair_orders(1) == [("new", "old")]


def test_summary_is_the_median_of_the_pairs_ratios_not_the_ratio_of_the_medians() -> None:
    # ratios 2.0, 0.5, 1.2 -> median 1.2; the medians of each, 10 and 10, would say 1.0
    pairs = [(20.0, 10.0), (5.0, 10.0), (12.0, 10.0)]
    got = br.pair_summary(pairs)
    assert got["ratios_new_old"] == [2.0, 0.5, 1.2]
    assert got["ratio_new_old"] == pytest.approx(1.2)
    assert got["new_s"] == pytest.approx(12.0)
    assert got["old_s"] == pytest.approx(10.0)
    assert got["pairs_new_old_s"] == [[20.0, 10.0], [5.0, 10.0], [12.0, 10.0]]


@pytest.mark.parametrize(
    ("flags", "configs"),
    [
        ([], {"reports", "no_reports"}),
        (["--reports", "--no-reports"], {"reports", "no_reports"}),
        (["--no-reports"], {"no_reports"}),
        (["--reports"], {"reports"}),
    ],
)
def test_configurations(flags: list[str], configs: set[str]) -> None:
    got = br.paired_configs(br.parse_args(["--against", "HEAD~1", "--jobs", "3", *flags]))
    assert set(got) == configs
    assert all(v[:2] == ("--jobs", "3") for v in got.values())
    assert ("--no-reports" in got.get("no_reports", ("--no-reports",))) and "--no-reports" not in got.get(
        "reports", ()
    )


def _git(repo: Path, *args: str) -> str:
    return subprocess.run(["git", "-C", str(repo), *args], capture_output=True, text=True, check=True).stdout


def _fake_repo(root: Path) -> Path:
    """A repository whose committed msdata cannot be imported, its work tree fixed (not committed)."""
    repo = root / "repo"
    (repo / "msdata" / "cli").mkdir(parents=True)
    (repo / "msdata" / "cli" / "__init__.py").write_text("")
    (repo / "msdata" / "__init__.py").write_text("import no_such_module_in_the_old_code\n")
    _git(repo.parent, "init", "-q", str(repo))
    _git(repo, "add", ".")
    _git(repo, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "broken")
    (repo / "msdata" / "__init__.py").write_text("")
    return repo


def test_old_code_that_cannot_be_imported_stops_with_the_tree_and_its_error_and_no_worktree_left(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    repo = _fake_repo(tmp_path)
    scratch = tmp_path / "scratch"
    monkeypatch.setattr(br.tempfile, "mkdtemp", lambda **_: (scratch.mkdir(), str(scratch))[1])
    with pytest.raises(SystemExit) as err:
        br.paired(br.parse_args(["--against", "HEAD", "--no-reports"]), repo=repo)
    msg = str(err.value.code)
    assert "the old (HEAD) code" in msg and str(scratch / "old") in msg
    assert "No module named 'no_such_module_in_the_old_code'" in msg
    assert "Traceback" not in msg.splitlines()[0]
    assert _git(repo, "worktree", "list", "--porcelain").count("worktree ") == 1
    assert not scratch.exists()


def test_a_revision_that_does_not_exist_is_a_clear_error(tmp_path: Path) -> None:
    repo = _fake_repo(tmp_path)
    with (
        pytest.raises(SystemExit, match="cannot check out 'no-such-rev'"),
        br.source_tree("no-such-rev", repo, tmp_path),
    ):
        pass
    assert _git(repo, "worktree", "list", "--porcelain").count("worktree ") == 1


def test_revision_names_the_commit_and_uncommitted_changes(tmp_path: Path) -> None:
    repo = _fake_repo(tmp_path)
    got = br.revision(repo)
    assert got["rev"] == _git(repo, "rev-parse", "HEAD").strip()
    assert got["uncommitted_changes"] is True  # msdata/__init__.py was fixed after the commit
    assert br.revision(repo / "msdata")["rev"] is None  # a folder inside a repository is not its tree


def test_the_scaled_session_is_a_valid_session_of_copies(tmp_path: Path) -> None:
    """``--scale`` replicates the sample: a manifest msdata accepts, every drive and participant once
    per copy, and a chained drive's ``after`` naming the drive of its own copy (the sample's split
    recordings, since 2026-12-23: the copies' ``after`` named the original drives, and ``--scale``
    stopped at the manifest's validation)."""
    from msdata.runner import sample_session_path
    from msdata.session import load_session

    sample = load_session(sample_session_path())
    copies = load_session(br.replicate_session(sample_session_path(), tmp_path / "big", 3))
    assert len(copies.drives) == 3 * len(sample.drives)
    assert len(copies.participants) == 3 * len(sample.participants)
    chained = {did: d.after for did, d in sample.drives.items() if d.after}
    assert chained  # the sample has split recordings
    for k in range(3):
        for did, after in chained.items():
            assert copies.drives[f"{did}_{k}"].after == f"{after}_{k}"
