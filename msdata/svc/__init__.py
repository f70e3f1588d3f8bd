"""The 6-DOF subjective vertical conflict (SVC) model of motion sickness (Kamiji et al. 2007; Wada,
Fujisawa & Doi 2018): head motion (ω, f in head axes) → motion sickness incidence (MSI, %); and its
MISC variant (Inoue, Dang, Liu et al. 2025) → the 0–10 misery scale MISC.

>>> from msdata.svc import simulate, get_params, PARAMETER_SETS
>>> sorted(PARAMETER_SETS)
['inoue2023', 'inoue2025_misc', 'wada2018', 'wada2018_driver']
>>> {name: p.quantity for name, p in PARAMETER_SETS.items()}["inoue2025_misc"]
'misc'

See :func:`simulate` and ``docs/svc.md`` (equations, parameter sets, methods and their accuracy);
:mod:`msdata.svc.validation` and :func:`fit` compare the model with, and fit it to, human data
(``docs/validation.md``).
"""

from __future__ import annotations

from msdata.svc.exposure import Exposure, simulate_exposure, simulate_exposure_ends
from msdata.svc.exposures import ExposureStimuli, make_exposure_stimuli, predict_exposures
from msdata.svc.fit import FitResult, fit
from msdata.svc.gravity import transport_gravity
from msdata.svc.model import METHODS, SVCResult, resample_input, simulate
from msdata.svc.params import (
    DEFAULT_PARAMS,
    DRIVER_GAIN_SETS,
    MISC_PARAMETER_FIELDS,
    PARAMETER_FIELDS,
    PARAMETER_SETS,
    MISCParams,
    ModelParams,
    SVCParams,
    get_params,
    passive_baseline,
)

__all__ = [
    "DEFAULT_PARAMS",
    "DRIVER_GAIN_SETS",
    "METHODS",
    "MISC_PARAMETER_FIELDS",
    "PARAMETER_FIELDS",
    "PARAMETER_SETS",
    "Exposure",
    "ExposureStimuli",
    "FitResult",
    "MISCParams",
    "ModelParams",
    "SVCParams",
    "SVCResult",
    "fit",
    "get_params",
    "make_exposure_stimuli",
    "passive_baseline",
    "predict_exposures",
    "resample_input",
    "simulate",
    "simulate_exposure",
    "simulate_exposure_ends",
    "transport_gravity",
]
