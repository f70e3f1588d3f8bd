"""A short mutation check: do the tests notice when the science is subtly wrong? Prints JSON.

Each mutation changes one line of the package the way a plausible bug would (a flipped sign, a wrong
constant, an off-by-one bound), in a temporary copy of ``msdata/``; the tests that should catch it run
against that copy (``PYTHONPATH`` first, so the copy is imported instead of the installed package). A
mutation is *killed* when at least one of them fails. Every mutation must be killed; a surviving one is
a hole in the tests. The list covers the places a reviewer or an earlier mutation study found unpinned
(the head roll relative to the vehicle, the inclusive run end, the pylon count, the mean relative head
roll, the window check's edge moves, the rest input) and the core formulas (the SVC kernel, W_f, the
Wilcoxon statistic, Holm, the per-run metrics, the roll sign).

Before anything runs, every mutation is checked (:func:`problems`): its text to change occurs exactly
once in its file, and every test file and test named for it exists. All problems are listed (each naming
the mutation and the file), then the script exits 2. ``tests/test_mutation_check.py`` runs the same
check, so a refactoring that moves a target breaks the test suite at once.

Usage::

    python pipelines/mutation_check.py [--only NAME ...] [--list] [--jobs N]

Exit code 0 when every mutation is killed, 1 when one survives or its run says nothing (pytest's usage
or internal error, or the mutant was not what the tests imported), 2 when a mutation's target or tests
are missing. One pytest run per mutation on the tests
named for it (``--jobs N``: N at a time); the JSON ends with the total wall time.
"""

from __future__ import annotations

import argparse
import ast
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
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
    # ---------------------------------------------------------------- the SVC model
    Mutation(
        "svc: rotating low-pass (otolith and its internal model) cross product sign",
        "svc/_kernels.py",
        "d[i] = ax * inv_tau - (wy * vz - wz * vy)",
        "d[i] = ax * inv_tau + (wy * vz - wz * vy)",
        ("tests/test_svc_accuracy.py",),
    ),
    Mutation(
        "svc: true gravity follows +ω × g",
        "svc/_kernels.py",
        "d[i] = -(wy * gz - wz * gy)",
        "d[i] = (wy * gz - wz * gy)",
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
        "svc: the MSI's Hill constant b not squared",
        "svc/_kernels.py",
        "1.0 / (tau_d * tau_a), 1.0 / (b * b),",
        "1.0 / (tau_d * tau_a), 1.0 / b,",
        ("tests/test_svc_accuracy.py::test_rk4_matches_dop853",),
    ),
    Mutation(
        "svc: the rest holds the last f instead of rest_f",
        "svc/exposure.py",
        "rest = _rest(state, last[0], last[1], rest_f, dt, n_rest, params, spec) if n_rest else np.empty(0)",
        "rest = _rest(state, last[0], last[1], last[1], dt, n_rest, params, spec) if n_rest else np.empty(0)",
        ("tests/test_svc_accuracy.py::test_the_rest_holds_rest_f_not_the_last_sample_of_f",),
    ),
    # ---------------------------------------------------------------- ISO 2631 doses
    Mutation(
        "sickness: W_f a–v transition Q4 = 0.80 instead of 0.86",
        "sickness.py",
        "_Q4, _Q5, _Q6 = 0.86, 0.80, 0.80",
        "_Q4, _Q5, _Q6 = 0.80, 0.80, 0.80",
        ("tests/test_sickness.py",),
    ),
    # ---------------------------------------------------------------- statistics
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
        "wilcoxon: sign of z flipped (T⁻ instead of T⁺ above its mean)",
        "stats/_signed_rank.py",
        "z = (rs.t_plus - rs.mu) / rs.sigma",
        "z = (rs.mu - rs.t_plus) / rs.sigma",
        ("tests/test_stats_wilcoxon.py",),
    ),
    Mutation(
        "holm: Bonferroni instead of Holm's step-down",
        "stats/_compare.py",
        "step[order] = np.maximum.accumulate(vals[order] * np.arange(vals.size, 0, -1))",
        "step[order] = np.maximum.accumulate(vals[order] * vals.size)",
        ("tests/test_stats_compare.py::test_holm_within_families",),
    ),
    # ---------------------------------------------------------------- head frames
    Mutation(
        "frames: roll sign flipped",
        "frames/_axes.py",
        "return _euler_zyx(_as_quat(earth_from_body))[:, 2]",
        "return -_euler_zyx(_as_quat(earth_from_body))[:, 2]",
        ("tests/test_frames.py",),
    ),
    Mutation(
        "frames: head relative to the vehicle composed the wrong way round",
        "frames/_head.py",
        "q_rel[sel] = compose(invert(earth_from_vehicle[sel]), q_head[sel])",
        "q_rel[sel] = compose(invert(q_head[sel]), earth_from_vehicle[sel])",
        ("tests/test_frames.py",),
    ),
    # ---------------------------------------------------------------- run segmentation and windows
    Mutation(
        "segment: the pylon count off by one",
        "segment.py",
        "return float(tk[a]), float(tk[b]), b - a + 1",
        "return float(tk[a]), float(tk[b]), b - a",
        ("tests/test_segment.py::test_slaloms_of_other_pylon_counts_are_cut_from_entry_to_exit",),
    ),
    Mutation(
        "runs: run window end exclusive",
        "pipeline/model_input.py",
        'i1 = int(np.searchsorted(t, seg.end_s + 1e-9, side="right"))',
        'i1 = int(np.searchsorted(t, seg.end_s - 1e-9, side="left"))',
        ("tests/test_pipeline.py::test_run_window_is_inclusive_at_both_edges",),
    ),
    Mutation(
        "runs: the head-coverage limit exclusive",
        "pipeline/run_metrics.py",
        "ok = head is not None and cov >= options.min_coverage",
        "ok = head is not None and cov > options.min_coverage",
        ("tests/test_pipeline.py::test_head_coverage_limit_is_inclusive",),
    ),
    # ---------------------------------------------------------------- per-run metrics
    Mutation(
        "metrics: the mean head roll relative to the vehicle from the absolute roll",
        "metrics.py",
        "MEAN_HEAD_ROLL_REL_DEG: math.degrees(float(np.nanmean(rel))),",
        "MEAN_HEAD_ROLL_REL_DEG: math.degrees(float(np.nanmean(roll))),",
        ("tests/test_metrics.py",),
    ),
    Mutation(
        "metrics: the demeaned RMS head roll not demeaned",
        "metrics.py",
        "RMS_HEAD_ROLL_DEMEANED_DEG: math.degrees(rms(roll, remove_mean=True)),",
        "RMS_HEAD_ROLL_DEMEANED_DEG: math.degrees(rms(roll)),",
        ("tests/test_metrics.py",),
    ),
    Mutation(
        "metrics: Pearson r with x not centred",
        "metrics.py",
        "    a = a[ok] - a[ok].mean()\n",
        "    a = a[ok]\n",
        ("tests/test_metrics.py",),
    ),
    Mutation(
        "metrics: the lag of the cross-correlation with the wrong sign",
        "metrics.py",
        "return lag / fs_hz, peak",
        "return -lag / fs_hz, peak",
        ("tests/test_metrics.py",),
    ),
    Mutation(
        "metrics: MSDV of a_y and a_z unweighted (no W_f)",
        "metrics.py",
        "vals = np.asarray(msdv(fill_nan(arr[:, ok]), fs_hz, weighted=True, axis=0), dtype=np.float64)",
        "vals = np.asarray(msdv(fill_nan(arr[:, ok]), fs_hz, weighted=False, axis=0), dtype=np.float64)",
        ("tests/test_metrics.py",),
    ),
    # ---------------------------------------------------------------- the drive model
    Mutation(
        "model: the run starts from the first sample of f, not from gravity in head axes",
        "pipeline/model.py",
        "g0=inp.g[0],",
        "g0=inp.f[0],",
        ("tests/test_pipeline.py::test_run_msi_from_the_signals_file_matches_an_independent_integration",),
    ),
    Mutation(
        "model: the rest holds the last f instead of gravity",
        "pipeline/model.py",
        "rest_f=[inp.g[e - 1] for e in ends],",
        "rest_f=[inp.f[e - 1] for e in ends],",
        ("tests/test_pipeline.py::test_run_msi_from_the_signals_file_matches_an_independent_integration",),
    ),
    Mutation(
        "model: the window check skips the end edge moving outward",
        "pipeline/model.py",
        "for a0, b0 in ((s0 - k, s1), (s0 + k, s1), (s0, s1 - k), (s0, s1 + k)):",
        "for a0, b0 in ((s0 - k, s1), (s0 + k, s1), (s0, s1 - k)):",
        ("tests/test_pipeline_model.py",),
    ),
    # ---------------------------------------------------------------- exposures (issue 21)
    Mutation(
        "model: the drive span starts at the first still period whatever drive_start says",
        "pipeline/model.py",
        'if options.drive_start == "first_still" and mountings.stills:',
        "if mountings.stills:",
        ("tests/test_exposures.py::test_drive_that_starts_moving",),
    ),
    Mutation(
        "exposures: the gap between two recordings dropped (the next one follows at once)",
        "pipeline/exposures.py",
        "m = max(0, round(gaps[i - 1] / dt) - 1)",
        "m = 0",
        ("tests/test_exposures.py::test_a_gap_between_recordings_is_rest",),
    ),
    Mutation(
        "exposures: the slalom input keeps the head's rotation outside the runs",
        "pipeline/exposures.py",
        "omega = w[:, None] * chain.omega",
        "omega = chain.omega",
        ("tests/test_exposures.py::test_every_exposure_is_recomputed_from_its_signals_file",),
    ),
    # ---------------------------------------------------------------- survival (issue 25)
    Mutation(
        "survival: a subject censored at an event time is not at risk there",
        "svc/survival.py",
        "at_risk = (t[None, :] >= times[:, None])",
        "at_risk = (t[None, :] > times[:, None])",
        ("tests/test_svc_user_data.py::test_kaplan_meier_by_hand",),
    ),
    Mutation(
        "survival: the log-log band's lower end with the wrong sign",
        "svc/survival.py",
        "low = surv ** np.exp(Z_95 * se)",
        "low = surv ** np.exp(-Z_95 * se)",
        ("tests/test_svc_user_data.py::test_kaplan_meier_and_band_equal_scipy_on_censored_data_with_ties",),
    ),
    Mutation(
        "survival: a censored subject counts F(c) instead of 1 - F(c)",
        "svc/survival.py",
        "1.0 - np.asarray(cdf_censor)",
        "np.asarray(cdf_censor)",
        ("tests/test_svc_user_data.py::test_censored_log_likelihood_of_an_exponential_by_hand",),
    ),
    # ---------------------------------------------------------------- orientation and heading (issue 22)
    Mutation(
        "ahrs: imufusion's w, x, y, z taken for x, y, z, w",
        "ahrs.py",
        "quat = wxyz[:, [1, 2, 3, 0]]",
        "quat = wxyz[:, [0, 1, 2, 3]]",
        ("tests/test_ahrs.py::test_a_still_tilted_sensor_settles_on_its_tilt_and_the_offset_is_removed",),
    ),
    Mutation(
        "ahrs: the estimated heading points backward (a_y = v r with the wrong sign)",
        "ahrs.py",
        'return (psi if corr > 0 else psi + np.pi), "turns"',
        'return (psi if corr < 0 else psi + np.pi), "turns"',
        ("tests/test_ahrs.py::test_the_heading_of_earth_axis_data_is_found_from_speeding_up_and_braking",),
    ),
)


def _node_problem(root: Path, node: str) -> str | None:
    """Why the pytest node id ``node`` (``tests/x.py`` or ``tests/x.py::test_name[...]``) does not exist
    under ``root``, or ``None``."""
    path, _, rest = node.partition("::")
    file = root / path
    if not file.is_file():
        return f"test file {path} not found"
    if rest:
        name = rest.split("::")[0].split("[")[0]
        text = file.read_text(encoding="utf-8")
        if not re.search(rf"^(?:async\s+)?(?:def|class)\s+{re.escape(name)}\b", text, flags=re.MULTILINE):
            return f"test {name} not found in {path}"
    return None


def _parses(source: str) -> bool:
    try:
        ast.parse(source)
    except SyntaxError:
        return False
    return True


def problems(mutations: Sequence[Mutation] = MUTATIONS, root: Path = ROOT) -> list[str]:
    """Every reason a mutation cannot run as meant: a duplicate name, a missing file, a text to change
    that does not occur exactly once, a replacement equal to it, a test file or test that does not exist.
    Each message names the mutation and the file."""
    out = []
    seen: set[str] = set()
    for m in mutations:
        if m.name in seen:
            out.append(f"mutation {m.name!r}: the name is used twice")
        seen.add(m.name)
        path = root / "msdata" / m.file
        if not path.is_file():
            out.append(f"mutation {m.name!r}: file msdata/{m.file} not found")
        else:
            text = path.read_text(encoding="utf-8")
            n = text.count(m.old)
            if n != 1:
                out.append(
                    f"mutation {m.name!r}: the text to change occurs {n} times in msdata/{m.file} "
                    "(expected exactly once; find where that code lives now)"
                )
            elif path.suffix == ".py" and not _parses(text.replace(m.old, m.new)):
                out.append(f"mutation {m.name!r}: the mutant of msdata/{m.file} is not valid Python")
        if m.new == m.old:
            out.append(f"mutation {m.name!r}: the replacement equals the text to change (msdata/{m.file})")
        if not m.tests:
            out.append(f"mutation {m.name!r}: no tests named (msdata/{m.file})")
        for node in m.tests:
            why = _node_problem(root, node)
            if why:
                out.append(f"mutation {m.name!r} (msdata/{m.file}): {why}")
    return out


def _apply(tree: Path, m: Mutation) -> None:
    path = tree / "msdata" / m.file
    text = path.read_text(encoding="utf-8")
    if text.count(m.old) != 1:  # checked before by problems(); the copy must be the same
        raise RuntimeError(
            f"mutation {m.name!r}: the text to change occurs {text.count(m.old)} times in {m.file}"
        )
    path.write_text(text.replace(m.old, m.new), encoding="utf-8")


def _status(returncode: int) -> str:
    """``"killed"`` when pytest failed a test (1) or could not import the mutant for collection (2),
    ``"survived"`` when all passed (0), ``"error"`` otherwise (pytest's internal error, a usage error
    such as an unknown node id, no test collected): that says nothing about the mutant."""
    return {0: "survived", 1: "killed", 2: "killed"}.get(returncode, "error")


def _run(m: Mutation, timeout_s: float) -> dict[str, object]:
    t0 = time.perf_counter()
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", ".pytest_cache")
    with tempfile.TemporaryDirectory(prefix="msdata-mutant-") as tmp:
        tree = Path(tmp)
        for part in ("msdata", "tests", "sample_data"):
            shutil.copytree(ROOT / part, tree / part, ignore=ignore)
        shutil.copy2(ROOT / "pyproject.toml", tree / "pyproject.toml")
        _apply(tree, m)
        # run from the copy: `python -m` puts the working directory first on sys.path, so the mutant is
        # what `import msdata` finds (checked below), not the installed package; numba's cache stays in
        # the copy too (a kernel compiled for one mutant is never loaded for another)
        env = {**os.environ, "PYTHONPATH": str(tree), "NUMBA_CACHE_DIR": str(tree / ".numba-cache")}
        cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *m.tests]
        try:
            proc = subprocess.run(
                cmd, cwd=tree, env=env, capture_output=True, text=True, check=False, timeout=timeout_s
            )
            status = _status(proc.returncode)
            last = (proc.stdout.strip().splitlines() or [""])[-1]
        except subprocess.TimeoutExpired:  # a mutant that hangs the tests is noticed too
            status, last = "killed", f"timed out after {timeout_s:g} s"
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
        "killed": status == "killed",
        "status": status,
        "mutant_imported": mutant_imported,
        "tests": list(m.tests),
        "seconds": round(time.perf_counter() - t0, 1),
        "last_line": last,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--only", nargs="*", default=None, help="run only mutations whose name contains these")
    ap.add_argument("--list", action="store_true", help="list the mutations and exit")
    ap.add_argument("--jobs", type=int, default=1, help="mutations run at the same time (default 1)")
    ap.add_argument("--timeout", type=float, default=1800.0, help="longest test run of one mutation, s")
    args = ap.parse_args(argv)
    if args.jobs < 1:
        ap.error(f"--jobs must be at least 1, got {args.jobs}")
    found = problems(MUTATIONS)  # the module's list at call time (a test may replace it)
    if found:
        for line in found:
            print(f"mutation_check: {line}", file=sys.stderr)
        print(f"mutation_check: {len(found)} problem(s); nothing was run", file=sys.stderr)
        return 2
    chosen = [m for m in MUTATIONS if not args.only or any(k in m.name for k in args.only)]
    if not chosen:
        ap.error(f"no mutation's name contains any of {args.only}")
    if args.list:
        print(
            json.dumps(
                [{"mutation": m.name, "file": f"msdata/{m.file}", "tests": m.tests} for m in chosen],
                indent=2,
                ensure_ascii=False,
            )
        )
        return 0
    t0 = time.perf_counter()
    with ThreadPoolExecutor(max_workers=args.jobs) as pool:  # each mutation is its own subprocess
        results = list(pool.map(lambda m: _run(m, args.timeout), chosen))
    wall = round(time.perf_counter() - t0, 1)
    survived = [r["mutation"] for r in results if r["status"] == "survived"]
    errors = [r["mutation"] for r in results if r["status"] == "error" or not r["mutant_imported"]]
    killed = sum(1 for r in results if r["killed"])
    report = {
        "mutations": results,
        "count": len(results),
        "killed": killed,
        "survived": survived,
        "errors": errors,
        "jobs": args.jobs,
        "wall_s": wall,
    }
    print(json.dumps(report, indent=2, ensure_ascii=False))
    print(
        f"mutation_check: {report['killed']} of {len(results)} mutations killed in {wall:g} s "
        f"(--jobs {args.jobs})",
        file=sys.stderr,
    )
    return 0 if killed == len(results) and not errors else 1


if __name__ == "__main__":
    raise SystemExit(main())
