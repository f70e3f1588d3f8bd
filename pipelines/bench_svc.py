"""Benchmark of :func:`msdata.svc.simulate`: prints one JSON document.

Measures, for 2 h of 100 Hz input (720 001 samples, a lateral sinusoid with head roll and yaw):

- Euler and RK4 on one core (``keep="msi"`` and ``keep="all"``), median of ``--repeats`` runs, steps/s;
- a batch of ``--batch`` such inputs with ``n_jobs=1`` and ``n_jobs=-1`` (all cores), speed-up;
- the JIT compile time (fresh subprocess with an empty numba cache) and the cache-load time (second
  fresh subprocess), both excluded from the timings above;
- a plain ``scipy.integrate.solve_ivp`` (RK45, default tolerances) run of the same model, its time,
  steps/s ratio and MSI difference (``--skip-scipy`` to leave it out);
- the MISC structure (``--misc-params``, default ``inoue2025_misc``): Euler and RK4 on the same input
  (``keep="misc"`` and ``keep="all"``), and its JIT compile / cache-load time.

``--sections`` picks what to run (default all: ``jit,single,batch,scipy,misc``), e.g.
``--sections misc`` for the MISC timings alone.

Usage::

    python pipelines/bench_svc.py [--repeats 7] [--batch 64] [--skip-scipy] [--sections ...]
        [--out bench_svc.json]

The numbers depend on the machine and on its load; run it on an idle machine and report medians.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

from msdata.fileio import atomic_write_text
from msdata.svc import PARAMETER_SETS, SVCParams, simulate

FloatArray = NDArray[np.float64]

N_SAMPLES = 720_001
DT = 0.01
SECTIONS = ("jit", "single", "batch", "scipy", "misc")
END_KEY = {"msi": "msi_end_pct", "misc": "misc_end"}  # the output at t = 7200 s, per quantity


def make_input(n: int = N_SAMPLES, seed: int = 0) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Lateral 0.2 Hz sinusoid (2 m/s²) with a small head roll and a slow yaw, head axes."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * DT
    W = 2 * np.pi * rng.uniform(0.15, 0.3)
    ay = 2.0 * np.sin(W * t)
    phi = 0.02 * ay
    dphi = 0.02 * 2.0 * W * np.cos(W * t)
    c, s = np.cos(phi), np.sin(phi)
    # head axes: f_head = Rx(φ)ᵀ (0, a_y, g)
    f = np.column_stack([np.zeros(n), c * ay + s * 9.81, -s * ay + c * 9.81])
    omega = np.column_stack([dphi, np.zeros(n), 0.05 * np.sin(0.3 * W * t)])
    return (
        np.asarray(t, dtype=np.float64),
        np.asarray(omega, dtype=np.float64),
        np.asarray(f, dtype=np.float64),
    )


def _median_time(fn: Any, repeats: int) -> tuple[float, list[float], float]:
    """(median wall time, all wall times, median process CPU time) of ``repeats`` calls, s.

    CPU time is less sensitive to other users of a shared machine than wall time; CPU / wall shows how
    many cores a parallel run really used.
    """
    times, cpus = [], []
    for _ in range(repeats):
        c0 = time.process_time()
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    return statistics.median(times), times, statistics.median(cpus)


def _compile_times(params: str = "wada2018") -> dict[str, float]:
    """Cold JIT compile (empty cache) and warm cache load, each in a fresh interpreter."""
    code = (
        "import time, numpy as np\n"
        "t0 = time.perf_counter()\n"
        "from msdata.svc import simulate\n"
        "t1 = time.perf_counter()\n"
        "t = np.arange(11) * 0.01; f = np.tile([0.0, 0.0, 9.81], (11, 1)); w = np.zeros((11, 3))\n"
        f"simulate(t, w, f, params={params!r})\n"
        "t2 = time.perf_counter()\n"
        f"simulate(t, np.stack([w, w]), np.stack([f, f]), params={params!r}, n_jobs=2)\n"
        "t3 = time.perf_counter()\n"
        "print(t1 - t0, t2 - t1, t3 - t2)\n"
    )
    out: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for label in ("cold", "warm"):
            res = subprocess.run(
                [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
            )
            imp, single, batch = (float(x) for x in res.stdout.split())
            out[f"{label}_import_s"] = imp
            out[f"{label}_first_call_single_s"] = single
            out[f"{label}_first_call_batch_s"] = batch
    return out


def _scipy_rk45(t: FloatArray, omega: FloatArray, f: FloatArray, name: str) -> dict[str, Any]:
    """The same model as a plain Python right-hand side for solve_ivp (RK45, default tolerances)."""
    from scipy.integrate import solve_ivp

    p = PARAMETER_SETS[name]
    if not isinstance(p, SVCParams):
        raise SystemExit(f"--params {name!r}: the SciPy comparison is written for the MSI sets")
    al, be = 1 / p.tau_d_s + 1 / p.tau_a_s, 1 / (p.tau_d_s * p.tau_a_s)
    U = np.hstack([omega, f])  # input, linear between samples (searchsorted: O(log n) per call)
    t0_, dt_ = float(t[0]), float(t[1] - t[0])
    last = t.size - 2

    def rhs(tt: float, x: FloatArray) -> FloatArray:
        k = min(max(int((tt - t0_) / dt_), 0), last)
        s = (tt - t[k]) / dt_
        u = U[k] + s * (U[k + 1] - U[k])
        w, ff = u[:3], u[3:]
        xc, yc, vs, vh, xh, q, g = x[0:3], x[3:6], x[6:9], x[9:12], x[12:15], x[15:18], x[18:21]
        ws = w + al * yc + be * xc
        fh = (p.K_a * (ff - g) + p.K_vc * q + p.K_ac * (ff - vs + vh)) / (1 + p.K_ac)
        whs = (xh + p.K_w * w + p.K_wc * ws) / (1 + p.K_wc)
        wh = p.K_w * w + p.K_wc * (ws - whs)
        dv = vs - vh
        uu = float(dv @ dv) / p.b_m_s2**2
        H = uu / (1 + uu)
        return np.concatenate(
            [
                yc,
                -al * yc - be * xc - w,
                (ff - vs) / p.tau_s - np.cross(ws, vs),
                (fh - vh) / p.tau_s - np.cross(whs, vh),
                -(xh + wh) / p.tau_d_s,
                dv,
                -np.cross(w, g),
                [(p.P_pct * H - x[22] - 2 * p.tau_I_s * x[21]) / p.tau_I_s**2, x[21]],
            ]
        )

    g0 = f[0]
    x0 = np.zeros(23)
    x0[6:9] = x0[9:12] = x0[18:21] = g0
    x0[15:18] = g0 / p.K_vc
    t0 = time.perf_counter()
    sol = solve_ivp(rhs, (float(t[0]), float(t[-1])), x0, method="RK45")
    wall = time.perf_counter() - t0
    return {
        "wall_s": wall,
        "nfev": int(sol.nfev),
        "n_steps_accepted": len(sol.t) - 1,
        "msi_end_pct": float(sol.y[22, -1]),
        "success": bool(sol.success),
    }


def _single_core(
    t: FloatArray, omega: FloatArray, f: FloatArray, params: str, keeps: tuple[str, str], repeats: int
) -> dict[str, Any]:
    """Euler and RK4 on one core for each ``keep``: median / min wall time, CPU time, steps/s, and the
    output at the end (MSI in % or MISC)."""
    simulate(t[:100], omega[:100], f[:100], params=params)  # load the compiled kernels (not timed)
    out: dict[str, Any] = {}
    ends: dict[str, float] = {}
    for method in ("euler", "rk4"):
        for keep in keeps:

            def run(method: str = method, keep: str = keep) -> None:
                res = simulate(t, omega, f, params=params, method=method, keep=keep)  # type: ignore[arg-type]
                ends[method] = float(res.output[-1])

            med, times, cpu = _median_time(run, repeats)
            out[f"{method}_keep_{keep}"] = {
                "median_s": med,
                "min_s": min(times),
                "median_cpu_s": cpu,
                "steps_per_s": (N_SAMPLES - 1) / med,
                END_KEY[PARAMETER_SETS[params].quantity]: ends[method],
            }
    return out


def main(argv: list[str] | None = None) -> dict[str, Any]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--batch", type=int, default=64)
    ap.add_argument("--batch-repeats", type=int, default=3)
    ap.add_argument("--skip-scipy", action="store_true")
    ap.add_argument("--params", default="wada2018", help="an MSI set")
    ap.add_argument("--misc-params", default="inoue2025_misc", help="a MISC set")
    ap.add_argument(
        "--sections", default=",".join(SECTIONS), help="comma-separated subset of " + ",".join(SECTIONS)
    )
    ap.add_argument("--out", default=None, help="also write the JSON here (atomically)")
    args = ap.parse_args(argv)
    sections = {x.strip() for x in args.sections.split(",") if x.strip()}
    if not sections <= set(SECTIONS):
        ap.error(f"unknown sections {sorted(sections - set(SECTIONS))}; choose from {', '.join(SECTIONS)}")
    if args.skip_scipy:
        sections.discard("scipy")
    if PARAMETER_SETS[args.params].quantity != "msi" or PARAMETER_SETS[args.misc_params].quantity != "misc":
        ap.error("--params must name an MSI set and --misc-params a MISC set")

    import numba

    report: dict[str, Any] = {
        "benchmark": "msdata.svc.simulate",
        "n_samples": N_SAMPLES,
        "duration_s": (N_SAMPLES - 1) * DT,
        "dt_s": DT,
        "params": args.params,
        "sections": sorted(sections),
        "machine": {
            "python": platform.python_version(),
            "numpy": np.__version__,
            "numba": numba.__version__,
            "cpu_count": os.cpu_count(),
            "numba_threads": numba.get_num_threads(),
            "loadavg_1min_at_start": os.getloadavg()[0],
            "note": "shared machine: timings are medians and may be inflated by other users",
        },
    }
    if "jit" in sections:
        report["jit"] = _compile_times(args.params)

    t, omega, f = make_input()
    if "single" in sections or "scipy" in sections:
        single = _single_core(t, omega, f, args.params, ("msi", "all"), args.repeats)
        single["targets_s"] = {"euler": 0.030, "rk4": 0.120}
        report["single_core"] = single

    if "batch" in sections:
        report["batch"] = _batch(t, args.params, args.batch, args.batch_repeats)

    if "scipy" in sections:
        sc = _scipy_rk45(t, omega, f, args.params)
        rk4 = report["single_core"]["rk4_keep_msi"]
        sc["steps_per_s_equivalent"] = (N_SAMPLES - 1) / sc["wall_s"]
        sc["speed_ratio_rk4_vs_scipy"] = sc["wall_s"] / rk4["median_s"]
        sc["speed_ratio_euler_vs_scipy"] = sc["wall_s"] / report["single_core"]["euler_keep_msi"]["median_s"]
        sc["msi_rel_diff_vs_rk4"] = sc["msi_end_pct"] / rk4["msi_end_pct"] - 1
        report["scipy_solve_ivp_rk45_default_tol"] = sc

    if "misc" in sections:
        misc = {"params": args.misc_params}
        misc.update(_single_core(t, omega, f, args.misc_params, ("misc", "all"), args.repeats))
        if "jit" in sections:
            misc["jit"] = _compile_times(args.misc_params)
        report["misc_single_core"] = misc
    report["machine"]["loadavg_1min_at_end"] = os.getloadavg()[0]

    text = json.dumps(report, indent=2)
    print(text)
    if args.out:
        atomic_write_text(args.out, text + "\n")
    return report


def _batch(t: FloatArray, params: str, b: int, repeats: int) -> dict[str, Any]:
    """b independent inputs, RK4 with keep="msi", n_jobs=1 versus all cores."""
    import numba

    wb = np.empty((b, N_SAMPLES, 3))
    fb = np.empty((b, N_SAMPLES, 3))
    for i in range(b):
        _, wb[i], fb[i] = make_input(seed=i)
    simulate(t[:100], wb[:2, :100], fb[:2, :100], params=params, n_jobs=-1)  # load the parallel kernel
    batch: dict[str, Any] = {"b": b, "keep": "msi", "method": "rk4"}
    for n_jobs in (1, -1):
        med, _, cpu = _median_time(
            lambda n_jobs=n_jobs: simulate(t, wb, fb, params=params, keep="msi", n_jobs=n_jobs),
            repeats,
        )
        batch[f"n_jobs_{n_jobs}_median_s"] = med
        batch[f"n_jobs_{n_jobs}_cores_used"] = cpu / med
        batch[f"n_jobs_{n_jobs}_steps_per_s"] = b * (N_SAMPLES - 1) / med
    batch["speedup"] = batch["n_jobs_1_median_s"] / batch["n_jobs_-1_median_s"]
    batch["threads"] = numba.get_num_threads()
    return batch


if __name__ == "__main__":
    main()
