"""Set-up shared by the numba kernel modules (``_kernels``, ``_kernels_misc``). Private.

- The numba cache folder. numba caches compiled kernels beside the source by default, i.e. inside
  site-packages, where the files outlive ``pip uninstall`` and break a later (editable) install. Unless
  the user chose a cache folder (``NUMBA_CACHE_DIR``), the per-user cache folder is used instead, in a
  sub-folder named after a hash of the kernel sources, the package's folder, the Python version and the
  numba release (environments sharing a folder invalidated each other's index): numba checks only the
  time stamp of the file that holds a cached function, not of the files it inlines code from (the
  integrator in ``_kernels`` inlines the right-hand side of ``_kernels_misc``, which inlines
  ``_kernels._sensory``), so a change to either file must start a fresh cache.
- :class:`Structure`, the Python-side description of one model's state vector.

Import this module before any ``@njit(cache=True)`` decorator of the kernel modules runs. Setting the
cache folder is a side effect at import on purpose, the documented exception: each ``@njit(cache=True)``
decorator reads numba's cache folder while its kernel module is imported, before any function could set it.
"""

from __future__ import annotations

import hashlib
import os
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numba as nb
import numpy as np
from numpy.typing import NDArray

_config = nb.config
if not getattr(_config, "CACHE_DIR", ""):
    _here = Path(__file__).resolve().parent
    _digest = hashlib.sha256(b"".join(p.read_bytes() for p in sorted(_here.glob("_kernels*.py"))))
    # one cache per installation, Python and numba: two environments (or two copies of the package) that
    # shared one folder kept invalidating each other's index (numba checks the source file's path and
    # time stamp), so kernels were compiled, and the cache written, at unpredictable moments
    _digest.update(f"{_here}|{sys.version}|{nb.__version__}".encode())
    _config.CACHE_DIR = str(  # type: ignore[attr-defined]
        Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
        / "msdata"
        / "numba"
        / _digest.hexdigest()[:16]
    )


@dataclass(frozen=True)
class Structure:
    """One model's state vector as the Python side needs it (the kernels hold the same numbers).

    Attributes
    ----------
    name
        Label used in logs (``"MSI"``, ``"MISC"``).
    nstate
        Number of scalar states.
    rest_slots
        First index of each 3-vector that equals g0 at rest (v_s, v̂_s, ĝ, g); every other state is 0.
    g_slot
        First index of the true gravity g (3 states).
    sickness_slots
        Indices of the states of the sickness stage (reset to 0 after a converging initialisation).
    constants
        The numba function turning the parameter array into the kernel's constants (its type selects
        the model's right-hand side when the integrator is compiled).
    """

    name: str
    nstate: int
    rest_slots: tuple[int, ...]
    g_slot: int
    sickness_slots: tuple[int, ...]
    constants: Callable[[NDArray[np.float64]], Any]

    def rest_state(self, g0: NDArray[np.float64]) -> NDArray[np.float64]:
        """The exact rest equilibrium for gravity ``g0`` ((b, 3), m/s², head axes): (b, nstate)."""
        x = np.zeros((g0.shape[0], self.nstate))
        for i in self.rest_slots:
            x[:, i : i + 3] = g0
        return x
