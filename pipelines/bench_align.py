"""Benchmark: align and compute every per-run metric (SVC excluded) for long drives; prints JSON.

Three 100 Hz streams (vehicle IMU with acc, gyro and orientation; the driver's and the passenger's
head orientation on their own clocks, offset and drifting) of a slalom drive with one run a minute are
built in memory; :func:`msdata.metrics.analyse_drive` then does clock estimation by cross-correlation
(with the drift fit), resampling, segmentation, frames and the metrics (``svc=False``). Targets
(issue 23): ≤ 1.5 s for 1 h on one core, time linear in the length (the exponent of a log–log fit over
the lengths, 15, 30, 60 and 120 min by default), and a 2-h drive (the same three streams) analysed with
the model (``svc=True``, the session's default parameter set) within 1.5 GB peak resident memory,
measured in a fresh process (``--peak-minutes``, 0 leaves it out) so that nothing earlier counts.

The processes are set up as msdata's workers are: the C allocator keeps freed memory for reuse
(:func:`msdata.runner.keep_freed_memory`; glibc only); ``--allocator default`` leaves its defaults, under
which a drive's NumPy temporaries come back as fresh pages (page faults, system time).

Usage::

    python pipelines/bench_align.py [--minutes 15 30 60 120] [--repeat 3] [--peak-minutes 120]
                                    [--allocator workers|default]
"""

from __future__ import annotations

import os

# one core: pin BLAS/FFT thread pools before numpy is imported, and the process to one CPU
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import resource  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

import msdata  # noqa: E402
from msdata.pipeline import analyse_drive, resolve_options  # noqa: E402
from msdata.runner import keep_freed_memory  # noqa: E402
from msdata.session import parse_manifest  # noqa: E402

FS = 100.0
G = 9.80665
TARGET_ONE_HOUR_S = 1.5
TARGET_PEAK_GB = 1.5


def make_streams(minutes: float, seed: int = 0) -> tuple[dict[str, msdata.Stream], int]:
    """The three streams of a slalom drive of ``minutes``, and the number of runs in it."""
    rng = np.random.default_rng(seed)
    T = 60.0 * minutes
    t = np.arange(0.0, T, 1 / FS)
    ay = np.zeros_like(t)
    starts = np.arange(20.0, T - 30.0, 60.0)
    f = 0.3
    for a in starts:
        m = (t >= a) & (t <= a + 6 / (2 * f))
        ay[m] = 2.0 * np.sin(2 * np.pi * f * (t[m] - a))
    v = 8.0
    psi = np.cumsum(ay / v) / FS
    phi_v = 0.01 * ay
    r_ev = Rotation.from_euler("ZYX", np.column_stack([psi, 0 * t, phi_v]))
    f_v = (
        Rotation.from_euler("x", phi_v[:, None]).inv().apply(np.column_stack([0 * t, ay, np.full_like(t, G)]))
    )
    w = (r_ev[:-1].inv() * r_ev[1:]).as_rotvec() * FS
    gyr = np.vstack([w[:1], 0.5 * (w[1:] + w[:-1]), w[-1:]])
    veh = msdata.build_stream(
        name="vehicle",
        t_s=t,
        acc=f_v + 0.05 * rng.normal(size=f_v.shape),
        gyr=gyr + 0.002 * rng.normal(size=gyr.shape),
        quat=r_ev.as_quat(),
        reference_frame="ENU",
        nominal_rate_hz=FS,
    )
    out = {"vehicle_imu": veh}
    for role, off, ppm in (("driver", 1.3, 30.0), ("passenger", -0.8, -45.0)):
        tau = t[: int((T - 10.0) * FS)]
        t_true = tau + off + ppm * 1e-6 * tau
        phi = (-0.03 if role == "driver" else 0.02) * np.interp(t_true, t, ay)
        psi_h = np.interp(t_true, t, psi) + 0.3 + 1e-4 * tau
        q = Rotation.from_euler("ZYX", np.column_stack([psi_h, 0 * tau, phi])).as_quat()
        out[f"head_orientation[{role}]"] = msdata.build_stream(
            name=role, t_s=tau, quat=q, reference_frame="ENU", nominal_rate_hz=FS
        )
    return out, len(starts)


def make_session(n_runs: int) -> Any:
    data = {
        "session": {"name": "bench"},
        "sensors": [
            {"id": "veh", "kind": "vehicle_imu"},
            {"id": "head", "kind": "head_orientation", "clock": {"method": "xcorr", "max_lag_s": 3.0}},
        ],
        "participants": [{"id": "A"}, {"id": "B"}],
        "drives": [
            {
                "id": "d",
                "condition": "mild",
                "runs": list(range(1, n_runs + 1)),
                "driver": "A",
                "passenger": "B",
                "vehicle_imu": {"sensor": "veh", "file": "v"},
                "head_orientation": {
                    "driver": {"sensor": "head", "file": "hd"},
                    "passenger": {"sensor": "head", "file": "hp"},
                },
            }
        ],
    }
    return parse_manifest(data, ".", check_files=False)


def peak_memory(minutes: float, allocator: str) -> dict[str, object]:
    """Peak RSS of one fresh process that builds a drive of ``minutes`` and analyses it with the model,
    its allocator set as ``allocator`` says (:func:`set_allocator`)."""
    code = (
        "import resource, sys; sys.path.insert(0, sys.argv[2]); import bench_align as b; "
        "b.set_allocator(sys.argv[3]); "
        "s, n = b.make_streams(float(sys.argv[1])); ses = b.make_session(n); "
        "r = b.analyse_drive(ses, 'd', b.resolve_options(ses), streams=s); "
        "print(len(r.runs), resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)"
    )
    here = str(Path(__file__).resolve().parent)
    out = subprocess.run(
        [sys.executable, "-c", code, str(minutes), here, allocator],
        capture_output=True,
        text=True,
        check=True,
    )
    runs, kib = out.stdout.split()[-2:]
    gb = int(kib) * 1024 / 1e9
    return {
        "minutes": minutes,
        "what": "a fresh process: build the three streams, analyse_drive with the model (svc=True)",
        "runs_found": int(runs),
        "peak_rss_gb": round(gb, 3),
        "target_peak_gb": TARGET_PEAK_GB,
        "meets_peak_target": gb <= TARGET_PEAK_GB,
    }


ALLOCATORS = {
    "workers": "freed memory kept for reuse, as in msdata's processes (msdata.runner.keep_freed_memory)",
    "default": "the C library's defaults",
}


def set_allocator(allocator: str) -> str:
    """Set this process's allocator as :data:`ALLOCATORS` names it; what it is, for the JSON."""
    if allocator == "workers" and not keep_freed_memory():
        return "the C library's defaults (keep_freed_memory: not glibc)"
    return ALLOCATORS[allocator]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, nargs="+", default=[15.0, 30.0, 60.0, 120.0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--peak-minutes", type=float, default=120.0, help="0: no peak-memory run")
    ap.add_argument("--allocator", choices=sorted(ALLOCATORS), default="workers")
    args = ap.parse_args(argv)
    allocator = set_allocator(args.allocator)
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    # warm-up: imports (scipy.signal, pandas) are not part of the per-drive cost
    s0, n0 = make_streams(2.0)
    warm = make_session(n0)
    analyse_drive(warm, "d", resolve_options(warm, svc=False), streams=s0)
    results = []
    for minutes in args.minutes:
        streams, n_runs = make_streams(minutes)
        session = make_session(n_runs)
        opts = resolve_options(session, svc=False)
        times = []
        cpu = []
        system = []
        res = None
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            c0 = time.process_time()
            k0 = resource.getrusage(resource.RUSAGE_SELF).ru_stime
            res = analyse_drive(session, "d", opts, streams=streams)
            system.append(resource.getrusage(resource.RUSAGE_SELF).ru_stime - k0)
            cpu.append(time.process_time() - c0)
            times.append(time.perf_counter() - t0)
        assert res is not None
        clock = {r["stream"]: r for r in res.alignment.to_dict("records")}
        results.append(
            {
                "minutes": minutes,
                "samples_per_stream": int(streams["vehicle_imu"].n_samples),
                "runs_expected": n_runs,
                "runs_found": len(res.runs),
                "median_s": statistics.median(times),
                "median_cpu_s": statistics.median(cpu),
                "median_system_s": statistics.median(system),  # of the CPU time: the kernel's (page faults)
                "times_s": times,
                "driver_offset_s": float(clock["head_orientation[driver]"]["offset_s"]),
                "driver_drift_ppm": float(clock["head_orientation[driver]"]["drift_ppm"]),
                "passenger_offset_s": float(clock["head_orientation[passenger]"]["offset_s"]),
                "passenger_drift_ppm": float(clock["head_orientation[passenger]"]["drift_ppm"]),
            }
        )
    x = np.log([r["minutes"] for r in results])
    y = np.log([r["median_s"] for r in results])
    yc = np.log([r["median_cpu_s"] for r in results])
    exponent = float(np.polyfit(x, y, 1)[0]) if len(results) >= 2 else float("nan")
    exponent_cpu = float(np.polyfit(x, yc, 1)[0]) if len(results) >= 2 else float("nan")
    one_hour = next((r["median_s"] for r in results if r["minutes"] == 60.0), None)
    one_hour_cpu = next((r["median_cpu_s"] for r in results if r["minutes"] == 60.0), None)
    peak = peak_memory(args.peak_minutes, args.allocator) if args.peak_minutes > 0 else None
    print(
        json.dumps(
            {
                "benchmark": "bench_align",
                "what": "analyse_drive(svc=False): xcorr clock + drift for 2 head streams, resample, "
                "segment, frames, metrics; 3 streams at 100 Hz",
                "python": sys.version.split()[0],
                "machine": platform.machine(),
                "cores_used": 1,
                "allocator": allocator,
                "repeat": args.repeat,
                "results": results,
                "exponent": exponent,
                "exponent_cpu": exponent_cpu,
                "one_hour_s": one_hour,
                "one_hour_cpu_s": one_hour_cpu,
                "target_one_hour_s": TARGET_ONE_HOUR_S,
                "meets_target": one_hour is not None and one_hour <= TARGET_ONE_HOUR_S,
                "peak_memory": peak,
                "note": "shared 2-core machine: medians of the repeats; CPU time (process_time) is the "
                "fairer number when other work competes for the core",
            },
            indent=2,
        )
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
