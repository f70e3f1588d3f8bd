"""The first module the batch runner's fork server imports (``multiprocessing`` forkserver preload).

Importing it makes the fork server die with the ``msdata run`` process that started it
(:func:`msdata._lifeline.die_with_parent`), and sets its allocator to keep freed memory for reuse
(:func:`msdata._malloc.keep_freed_memory`), for it and the workers it forks. It is never imported
anywhere else: in another process it would tie that process's life to its parent's.
"""

from __future__ import annotations

from msdata._lifeline import die_with_parent
from msdata._malloc import keep_freed_memory

die_with_parent()
keep_freed_memory()
