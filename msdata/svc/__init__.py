"""The 6-DOF subjective vertical conflict (SVC) model of motion sickness (Kamiji et al. 2007; Wada,
Fujisawa & Doi 2018): head motion (ω, f in head axes) → motion sickness incidence (MSI, %).

>>> from msdata.svc import simulate, get_params, PARAMETER_SETS
>>> sorted(PARAMETER_SETS)
['inoue2023', 'wada2018', 'wada2018_driver']

See :func:`simulate` and ``docs/svc.md`` (equations, parameter sets, methods and their accuracy);
:mod:`msdata.svc.validation` and :func:`fit` compare the model with, and fit it to, human data
(``docs/validation.md``).
"""

from __future__ import annotations

from msdata.svc.fit import FitResult, fit
from msdata.svc.model import METHODS, SVCResult, resample_input, simulate
from msdata.svc.params import DEFAULT_PARAMS, PARAMETER_FIELDS, PARAMETER_SETS, SVCParams, get_params

__all__ = [
    "DEFAULT_PARAMS",
    "METHODS",
    "PARAMETER_FIELDS",
    "PARAMETER_SETS",
    "FitResult",
    "SVCParams",
    "SVCResult",
    "fit",
    "get_params",
    "resample_input",
    "simulate",
]
