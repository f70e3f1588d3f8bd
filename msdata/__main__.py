"""``python -m msdata`` is the same as the ``msdata`` command."""

from msdata._entry import main

main()
