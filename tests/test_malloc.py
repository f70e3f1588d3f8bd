"""msdata._malloc.keep_freed_memory: NumPy temporaries reuse the heap's pages instead of faulting in
fresh ones (glibc), in this process and in the batch runner's fork server and its workers."""

from __future__ import annotations

import os
import platform
import sys
from pathlib import Path

import pytest
from scripts import python_words

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.skipif(
    not sys.platform.startswith("linux") or platform.libc_ver()[0] != "glibc", reason="glibc's allocator"
)

# 20 arrays of 3.2 MB alive at once, then freed, six times: the page faults of the last five
_FAULTS = """
import resource, sys
import numpy as np
{setup}
def work():
    arrays = [np.ones(400_000) for _ in range(20)]
    del arrays
work()
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(5):
    work()
print(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
"""


def _faults(setup: str) -> int:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    (n,) = python_words(_FAULTS.format(setup=setup), env=env)
    return int(n)


def test_freed_memory_is_reused_instead_of_faulted_in_again() -> None:
    """With glibc's defaults the 64 MB freed at the heap's top go back to the system each time and come
    back as fresh pages (one fault per 4 KiB page: about 16 000 a round); kept, they are reused."""
    default = _faults("")
    kept = _faults("from msdata._malloc import keep_freed_memory; assert keep_freed_memory()")
    assert default > 5 * 10_000, default  # the defaults fault the 64 MB in again every round
    assert kept < default / 50, (kept, default)


def test_the_fork_server_sets_it_for_its_workers() -> None:
    """The fork server's first import (``msdata._forkserver``) sets the allocator, so every worker it
    forks reuses freed memory too."""
    kept = _faults("import msdata._forkserver")
    assert kept < 1000, kept


def test_it_says_whether_it_applied() -> None:
    from msdata._malloc import keep_freed_memory

    assert keep_freed_memory() is True
