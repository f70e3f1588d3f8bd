"""A short mutation check: do the tests notice when the science is subtly wrong? Prints JSON.

Each mutation changes one line of the package the way a plausible bug would (a flipped sign, a wrong
constant, an off-by-one bound), in a temporary copy of ``msdata/``; the tests that should catch it run
against that copy (``PYTHONPATH`` first, so the copy is imported instead of the installed package). A
mutation is *killed* when at least one of them fails. Every mutation must be killed; a surviving one is
a hole in the tests. The list covers the places a reviewer found unpinned once (the head roll relative
to the vehicle, the inclusive run end) and the core formulas (the SVC kernel, the Wilcoxon variance,
the roll sign).

Usage::

    python pipelines/mutation_check.py [--only NAME ...] [--list]

Exit code 0 when every mutation is killed, 1 otherwise. Takes a few minutes (one pytest run per
mutation on the tests named for it).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Mutation:
    """One textual change of ``file`` (relative to ``msdata/``): ``old`` (which must occur exactly once)
    becomes ``new``; ``tests`` are the pytest node ids or files expected to catch it."""

    name: str
    file: str
    old: str
    new: str
    tests: tuple[str, ...]


MUTATIONS = (
    Mutation(
        "svc: otolith LP cross product sign",
        "svc/_kernels.py",
        "d[V] = asx * inv_tau - (wsy * vsz - wsz * vsy)",
        "d[V] = asx * inv_tau + (wsy * vsz - wsz * vsy)",
        ("tests/test_svc_accuracy.py",),
    ),
    Mutation(
        "svc: true gravity follows +ω × g",
        "svc/_kernels.py",
        "d[V + 12] = -(wy * gz - wz * gy)",
        "d[V + 12] = (wy * gz - wz * gy)",
        ("tests/test_svc_accuracy.py",),
    ),
    Mutation(
        "svc: vertical conflict integral gain dropped",
        "svc/_kernels.py",
        "d[V + 9] = K_vc * dvx",
        "d[V + 9] = dvx",
        ("tests/test_svc.py", "tests/test_svc_accuracy.py"),
    ),
    Mutation(
        "wilcoxon: tie correction /24 instead of /48",
        "stats/_signed_rank.py",
        "var -= float(np.sum(tie_t**3 - tie_t)) / 48.0",
        "var -= float(np.sum(tie_t**3 - tie_t)) / 24.0",
        ("tests/test_stats_wilcoxon.py",),
    ),
    Mutation(
        "wilcoxon: continuity correction always applied",
        "stats/_signed_rank.py",
        "    if correction:\n        s = ",
        "    if True:\n        s = ",
        ("tests/test_stats_wilcoxon.py", "tests/test_stats_compare.py"),
    ),
    Mutation(
        "stats: a pair is dropped only when both of its cells are unsound",
        "stats/_compare.py",
        'unsound = ~(both["_sx"].astype(bool) & both["_sy"].astype(bool))',
        'unsound = ~(both["_sx"].astype(bool) | both["_sy"].astype(bool))',
        ("tests/test_stats_session.py::test_unsound_cells_are_left_out_and_named",),
    ),
    Mutation(
        "stats: the paired share counts a zero difference as positive",
        "stats/_signed_rank.py",
        '"share_positive": (n_pos + 0.5 * zeros) / float(xv.size),',
        '"share_positive": (n_pos + zeros) / float(xv.size),',
        ("tests/test_stats_session.py::test_the_paired_share_by_hand",),
    ),
    Mutation(
        "frames: roll sign flipped",
        "frames.py",
        "return _euler_zyx(_as_quat(earth_from_body))[:, 2]",
        "return -_euler_zyx(_as_quat(earth_from_body))[:, 2]",
        ("tests/test_frames.py",),
    ),
    Mutation(
        "frames: head relative to the vehicle composed the wrong way round",
        "frames.py",
        "q_rel[sel] = compose(invert(vehicle.earth_from_vehicle[sel]), q_head[sel])",
        "q_rel[sel] = compose(invert(q_head[sel]), vehicle.earth_from_vehicle[sel])",
        ("tests/test_frames.py",),
    ),
    Mutation(
        "runs: run window end exclusive",
        "pipeline/run_metrics.py",
        'i1 = int(np.searchsorted(t, seg.end_s + 1e-9, side="right"))',
        'i1 = int(np.searchsorted(t, seg.end_s - 1e-9, side="left"))',
        ("tests/test_pipeline.py::test_run_window_is_inclusive_at_both_edges",),
    ),
    Mutation(
        "model: the run starts from the first sample of f, not from gravity in head axes",
        "pipeline/model.py",
        'g0=inp["g"][0],',
        'g0=inp["f"][0],',
        ("tests/test_pipeline.py::test_run_msi_from_the_signals_file_matches_an_independent_integration",),
    ),
    Mutation(
        "model: the rest holds the last f instead of gravity",
        "pipeline/model.py",
        'rest_f=inp["g"][-1],',
        'rest_f=inp["f"][-1],',
        ("tests/test_pipeline.py::test_run_msi_from_the_signals_file_matches_an_independent_integration",),
    ),
)


def _apply(tree: Path, m: Mutation) -> None:
    path = tree / "msdata" / m.file
    text = path.read_text(encoding="utf-8")
    if text.count(m.old) != 1:
        raise SystemExit(
            f"mutation {m.name!r}: the text to change occurs {text.count(m.old)} times in {m.file}"
        )
    path.write_text(text.replace(m.old, m.new), encoding="utf-8")


def _run(m: Mutation) -> dict[str, object]:
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="msdata-mutant-") as tmp:
        tree = Path(tmp)
        for part in ("msdata", "tests", "sample_data"):
            shutil.copytree(ROOT / part, tree / part)
        shutil.copy2(ROOT / "pyproject.toml", tree / "pyproject.toml")
        _apply(tree, m)
        # run from the copy: `python -m` puts the working directory first on sys.path, so the mutant is
        # what `import msdata` finds (checked below), not the installed package
        env = {**os.environ, "PYTHONPATH": str(tree)}
        cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *m.tests]
        proc = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True, check=False)
        where = subprocess.run(
            [sys.executable, "-c", "import msdata; print(msdata.__file__)"],
            cwd=tree,
            env=env,
            capture_output=True,
            text=True,
            check=False,
        ).stdout
        mutant_imported = where.startswith(str(tree))
    return {
        "mutation": m.name,
        "file": f"msdata/{m.file}",
        "killed": proc.returncode != 0,
        "mutant_imported": mutant_imported,
        "tests": list(m.tests),
        "seconds": round(time.perf_counter() - t0, 1),
        "last_line": (proc.stdout.strip().splitlines() or [""])[-1],
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", default=None, help="run only mutations whose name contains these")
    ap.add_argument("--list", action="store_true", help="list the mutations and exit")
    args = ap.parse_args(argv)
    chosen = [m for m in MUTATIONS if not args.only or any(k in m.name for k in args.only)]
    if args.list:
        print(json.dumps([m.name for m in chosen], indent=2))
        return 0
    results = [_run(m) for m in chosen]
    survived = [r["mutation"] for r in results if not r["killed"]]
    print(
        json.dumps(
            {"mutations": results, "killed": len(results) - len(survived), "survived": survived}, indent=2
        )
    )
    return 0 if not survived and all(r["mutant_imported"] for r in results) else 1


if __name__ == "__main__":
    raise SystemExit(main())
