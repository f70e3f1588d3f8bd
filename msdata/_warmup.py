"""Warm-up imported by the batch runner's fork server (``multiprocessing`` forkserver preload).

Importing this module loads the compiled SVC kernels from numba's cache and exercises matplotlib's PDF
and text machinery (the reports' rc settings and fonts) once, in the fork server, so that every worker
process forked from it starts with both ready instead of paying for them again in each worker. It
computes nothing that is kept and has no other effect; it is never imported by the library itself.
"""

from __future__ import annotations

import io


def warm_up() -> None:
    """Run the SVC model on a few samples and render one small PDF page in memory."""
    import numpy as np

    from msdata import svc

    n = 16
    t = np.arange(n) * 0.01
    omega = np.zeros((n, 3))
    f = np.tile([0.0, 0.0, 9.81], (n, 1))
    svc.simulate(t, omega, f, keep="msi")
    svc.simulate(t, omega, f)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.backends.backend_pdf import PdfPages

    from msdata.report._pdf import RC, _quiet_font_lookup

    with _quiet_font_lookup(), plt.rc_context(RC):  # type: ignore[arg-type]
        fig, ax = plt.subplots()
        ax.plot([0.0, 1.0], [0.0, 1.0])
        ax.set_ylabel("a_y [m/s²] (+ = left)")
        fig.text(0.1, 0.1, "warm-up", family="monospace")
        with PdfPages(io.BytesIO()) as pdf:
            pdf.savefig(fig)
        plt.close(fig)


warm_up()
