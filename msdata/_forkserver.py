"""The first module the batch runner's fork server imports (``multiprocessing`` forkserver preload).

Importing it makes the fork server die with the ``msdata run`` process that started it
(:func:`msdata._lifeline.die_with_parent`). It is never imported anywhere else: in another process it
would tie that process's life to its parent's.
"""

from __future__ import annotations

from msdata._lifeline import die_with_parent

die_with_parent()
