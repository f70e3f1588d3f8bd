"""Warm-up imported by the batch runner's fork server (``multiprocessing`` forkserver preload).

A fork-server preload can only import modules, so this module is one of the few places in msdata whose
import does work (with ``msdata._forkserver`` and ``msdata._warmup_report``): it loads the compiled SVC
kernels from numba's cache, once, in the fork server, so that every worker forked from it starts with
them ready instead of paying for them again. It keeps nothing and has no other effect; it is never
imported by the library itself.
"""

from __future__ import annotations

import numpy as np

from msdata import svc


def warm_up() -> None:
    """Run the SVC model on a few samples. Any failure is ignored: the warm-up only saves time, and a
    fork server that died of it (numba unable to write its cache on a full disk) would take every
    worker with it; the workers then meet the same problem in their own task, where the runner
    reports it."""
    try:
        _warm_up()
    except Exception:  # see the docstring
        return


def _warm_up() -> None:
    n = 16
    t = np.arange(n) * 0.01
    omega = np.zeros((n, 3))
    f = np.tile([0.0, 0.0, 9.81], (n, 1))
    svc.simulate(t, omega, f, keep="msi")
    svc.simulate(t, omega, f)
    svc.simulate_exposure(t, omega, f, g0=f[0], rest_f=f[0], rest_s=1.0)  # the adaptive rest's kernel


warm_up()
