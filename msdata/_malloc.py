"""The C allocator's settings of msdata's processes: freed memory kept for reuse (issue 23).

glibc's ``malloc`` gives freed memory at the top of its heap back to the system once more than its trim
threshold is free there (at most 64 MiB by default), and serves blocks above its mmap threshold (up to
32 MiB) with a mapping of their own, unmapped when freed. NumPy's temporaries on an hour of 100 Hz
samples are 3–12 MB each, and a drive's analysis allocates and frees thousands of them: each came back
as fresh pages that the kernel zero-fills on first touch, about 130 000 page faults and 0.4–0.9 s of
system time in the 3.7 s of ``bench_align``'s hour (1.9–3.1 s in its 2-h drive). With
:func:`keep_freed_memory` the heap keeps up to :data:`TRIM_THRESHOLD_BYTES` free and serves blocks up to
:data:`MMAP_THRESHOLD_BYTES` itself, so the same pages are used again: the faults drop to a few dozen,
and the peak resident memory stays the same (it is the largest set of arrays alive at once; freed
memory is reused, not added to it). Between two drives a worker keeps what its larger drive needed.

Results cannot change: only where the bytes of an array live does. Other C libraries (musl, macOS,
Windows) are left as they are.
"""

from __future__ import annotations

TRIM_THRESHOLD_BYTES = 1 << 30
"""Free memory the heap keeps at its top before it gives any back (glibc ``M_TRIM_THRESHOLD``): 1 GiB,
above the free memory of a 2-h drive's analysis between two of its stages."""

MMAP_THRESHOLD_BYTES = 32 << 20
"""Blocks up to this size come from the heap, larger ones are mapped on their own (glibc
``M_MMAP_THRESHOLD``): 32 MiB, glibc's largest (an (n, 4) float array of a 2-h drive at 100 Hz is 23 MB)."""

_M_TRIM_THRESHOLD = -1  # glibc <malloc.h>
_M_MMAP_THRESHOLD = -3


def keep_freed_memory() -> bool:
    """Set this process's glibc allocator to keep freed memory (the module's docstring says why), for
    itself and every process it forks afterwards; True when set, False off glibc (nothing changed).

    ``msdata``'s command line sets it first thing, and so does the batch runner's fork server, whose
    workers analyse the drives; a script that calls the pipeline on long drives can call it too
    (``msdata.runner.keep_freed_memory``).
    """
    try:
        import ctypes

        libc = ctypes.CDLL(None)
        mallopt = libc.mallopt
        libc.gnu_get_libc_version  # noqa: B018  (glibc only: musl has a mallopt that does nothing)
    except (ImportError, OSError, AttributeError, TypeError):  # no ctypes, not glibc, Windows
        return False
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt.restype = ctypes.c_int
    return bool(mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES)) and bool(
        mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES)
    )
