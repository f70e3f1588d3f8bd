"""Parameter sets of the 6-DOF subjective vertical conflict (SVC) model, as frozen, validated data.

Four named sets ship with msdata (:data:`PARAMETER_SETS`). Three are sets of the MSI model
(:class:`SVCParams`: canals with adaptation, output the motion sickness incidence MSI in %):

========================  ====  ====  ====  ====  ====  =====  =====  =====  =====  =====  ====
name                      K_a   K_w   K_wc  K_vc  K_ac  τ [s]  τ_d    τ_a    b      τ_I    P
========================  ====  ====  ====  ====  ====  =====  =====  =====  =====  =====  ====
``wada2018`` (default)    0.1   0.8   5     5     1.0   5      7      190    0.5    720    85
``wada2018_driver``       0.5   0.9   5     5     1.0   5      7      190    0.5    720    85
``inoue2023``             0.1   0.1   10    5     0.5   2      7      190    0.5    720    85
========================  ====  ====  ====  ====  ====  =====  =====  =====  =====  =====  ====

``wada2018`` is Table 1 of Wada, Fujisawa & Doi (2018) (τ from Bos & Bles 2002; τ_I = 12 min);
``wada2018_driver`` the driver gains of that paper's Section 4.2.3; ``inoue2023`` the re-tuned "IN1"
set of Inoue, Liu & Wada (SAE 2023-01-0176). τ_d, τ_a, τ, τ_I in seconds, b in m/s², P in percent.

One is a set of the MISC model (:class:`MISCParams`: first-order canals, an Oman–Hill style symptom
stage, output the 0–10 misery scale MISC) of Inoue, Dang, Liu et al. (2025), Exp Brain Res 243:108,
the paper's set averaged over participants:

========================  ====  ====  ====  ====  ====  =====  =====  ====  ======  ======  ====
name                      K_a   K_w   K_wc  K_vc  K_ac  τ [s]  τ_d    b     β₁ [s]  β₂ [s]  K
========================  ====  ====  ====  ====  ====  =====  =====  ====  ======  ======  ====
``inoue2025_misc``        0.1   0.1   10    5     0.5   2      7      1.9   23.9    277     5.97
========================  ====  ====  ====  ====  ====  =====  =====  ====  ======  ======  ====

Each set says what it predicts in ``quantity`` (``"msi"`` or ``"misc"``).

Users may pass their own :class:`SVCParams` / :class:`MISCParams`, a mapping of field names, or override
single gains:

>>> p = get_params("wada2018", K_a=0.5)
>>> p.K_a, p.K_w, p.name
(0.5, 0.8, 'wada2018+K_a=0.5')
>>> q = get_params("inoue2025_misc", b_m_s2=2.5)
>>> q.b_m_s2, q.K, q.quantity
(2.5, 5.97, 'misc')
>>> get_params("nope")
Traceback (most recent call last):
...
msdata.errors.ParameterError: unknown SVC parameter set (field 'params'): expected one of 'wada2018', \
'wada2018_driver', 'inoue2023', 'inoue2025_misc', found 'nope'. Fix: pass one of these names, an \
SVCParams or MISCParams, or a mapping of parameter values.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, ClassVar, Literal, Self, TypeAlias, overload

import numpy as np
from numpy.typing import NDArray

from msdata.errors import ParameterError, describe

__all__ = [
    "DEFAULT_PARAMS",
    "DRIVER_GAIN_SETS",
    "MISC_PARAMETER_FIELDS",
    "MISC_PARAMETER_RANGES",
    "MSI_PARAMETER_SETS",
    "PARAMETER_FIELDS",
    "PARAMETER_RANGES",
    "PARAMETER_SETS",
    "MISCParams",
    "ModelParams",
    "SVCParams",
    "get_msi_params",
    "get_params",
    "modelled_rows",
    "models_role",
    "passive_baseline",
    "range_text",
    "ranges_of",
]

# name -> (lower bound, lower bound inclusive?, upper bound or None, unit, meaning)
_Range: TypeAlias = tuple[float, bool, float | None, str, str]
_COMMON: dict[str, _Range] = {
    "K_a": (0.0, True, None, "1", "efference-copy / somatosensory gain on the true acceleration"),
    "K_w": (0.0, True, None, "1", "efference-copy / somatosensory gain on the angular velocity"),
    "K_wc": (0.0, True, None, "1", "angular-velocity conflict feedback gain"),
    "K_vc": (0.0, False, None, "1/s", "vertical conflict integral gain"),
    "K_ac": (0.0, True, None, "1", "acceleration conflict feedback gain"),
    "tau_s": (0.0, False, None, "s", "canal-otolith interaction (LP) time constant"),
    "tau_d_s": (0.0, False, None, "s", "semicircular canal cupula time constant"),
}
_RANGES: dict[str, _Range] = {
    **_COMMON,
    "tau_a_s": (0.0, False, None, "s", "semicircular canal adaptation time constant"),
    "b_m_s2": (0.0, False, None, "m/s²", "Hill function half-saturation conflict"),
    "tau_I_s": (0.0, False, None, "s", "MSI second-order lag time constant"),
    "P_pct": (0.0, False, 100.0, "%", "MSI saturation level"),
}
_MISC_RANGES: dict[str, _Range] = {
    **_COMMON,
    "b_m_s2": (0.0, False, None, "m/s²", "Hill function half-saturation conflict"),
    "beta1_s": (0.0, False, None, "s", "time constant of the fast symptom path"),
    "beta2_s": (0.0, False, None, "s", "time constant of the slow symptom path"),
    "K": (0.0, True, None, "1", "gain of the fast symptom path on H·u_s"),
}

PARAMETER_FIELDS: tuple[str, ...] = tuple(_RANGES)
"""Field names of :class:`SVCParams`, in the order the kernels receive them."""

MISC_PARAMETER_FIELDS: tuple[str, ...] = tuple(_MISC_RANGES)
"""Field names of :class:`MISCParams`, in the order the kernels receive them."""


class _Validated:
    """Validation and helpers shared by the frozen parameter dataclasses (fields given by ``_ranges``)."""

    _ranges: ClassVar[Mapping[str, _Range]]
    quantity: ClassVar[Literal["msi", "misc"]]
    name: str

    @classmethod
    def fields(cls) -> tuple[str, ...]:
        """The numeric field names, in kernel order."""
        return tuple(cls._ranges)

    def __post_init__(self) -> None:
        for fname, (lo, lo_incl, hi, unit, meaning) in self._ranges.items():
            raw = getattr(self, fname)
            if isinstance(raw, bool) or not isinstance(raw, int | float | np.floating | np.integer):
                raise ParameterError(
                    describe(
                        f"SVC parameter {fname} ({meaning}) is not a number",
                        field=fname,
                        expected=f"a real number in {_range_text(self._ranges[fname])} {unit}",
                        found=repr(raw),
                    )
                )
            val = float(raw)
            ok = math.isfinite(val) and (val >= lo if lo_incl else val > lo) and (hi is None or val <= hi)
            if not ok:
                raise ParameterError(
                    describe(
                        f"invalid SVC parameter {fname} ({meaning}) in set {self.name!r}",
                        field=fname,
                        expected=f"a finite number in {_range_text(self._ranges[fname])} {unit}",
                        found=repr(val),
                    )
                )
            object.__setattr__(self, fname, val)
        object.__setattr__(self, "name", str(self.name))

    def to_dict(self) -> dict[str, Any]:
        """The set as a plain dict (the parameter fields and ``name``)."""
        return dataclasses.asdict(self)  # type: ignore[call-overload]

    def as_array(self) -> NDArray[np.float64]:
        """The numeric fields as a float64 array in :meth:`fields` order (kernel input)."""
        return np.array([getattr(self, k) for k in self._ranges], dtype=np.float64)

    def replace(self, **changes: Any) -> Self:
        """A validated copy with some fields changed (the name records the changes unless given)."""
        unknown = sorted(set(changes) - set(self._ranges) - {"name"})
        if unknown:
            raise ParameterError(
                describe(
                    f"unknown SVC parameter for a {type(self).__name__} set",
                    field=unknown[0],
                    expected="one of " + ", ".join(self._ranges),
                    found=", ".join(repr(u) for u in unknown),
                )
            )
        if "name" not in changes and changes:
            tag = ",".join(f"{k}={changes[k]!r}" for k in changes)
            changes = {**changes, "name": f"{self.name}+{tag}"}
        return dataclasses.replace(self, **changes)  # type: ignore[type-var]


@dataclass(frozen=True)
class SVCParams(_Validated):
    """One parameter set of the 6-DOF SVC model with MSI output (frozen; validated on construction).

    Attributes
    ----------
    K_a
        Gain of the true acceleration a = f − g fed to the internal model (0 = no efference copy,
        1 = perfect), dimensionless, ≥ 0.
    K_w
        Gain of the true angular velocity ω fed to the internal model, dimensionless, ≥ 0.
    K_wc
        Feedback gain of the angular-velocity conflict Δω, dimensionless, ≥ 0.
    K_vc
        Integral gain of the vertical conflict Δv (ĝ = K_vc ∫Δv dt), 1/s, > 0.
    K_ac
        Feedback gain of the acceleration conflict Δa, dimensionless, ≥ 0.
    tau_s
        Time constant τ of the canal–otolith interaction LP (and of its internal copy), s, > 0.
    tau_d_s
        Cupula time constant τ_d of the semicircular canal model, s, > 0.
    tau_a_s
        Adaptation time constant τ_a of the semicircular canal model, s, > 0.
    b_m_s2
        Hill-function constant b: the conflict |Δv| at which H = 1/2, m/s², > 0.
    tau_I_s
        Time constant τ_I of the MSI lag P/(τ_I s + 1)², s, > 0.
    P_pct
        Saturation level P of the MSI, percent, in (0, 100].
    name
        Label recorded in results (``"wada2018"``, ``"wada2018+K_a=0.5"``, ``"custom"``).
    quantity
        ``"msi"`` (class attribute): results of these sets hold the MSI, %.
    """

    _ranges: ClassVar[Mapping[str, _Range]] = MappingProxyType(_RANGES)
    quantity: ClassVar[Literal["msi", "misc"]] = "msi"

    K_a: float
    K_w: float
    K_wc: float
    K_vc: float
    K_ac: float
    tau_s: float
    tau_d_s: float
    tau_a_s: float
    b_m_s2: float
    tau_I_s: float  # noqa: N815
    P_pct: float
    name: str = "custom"


@dataclass(frozen=True)
class MISCParams(_Validated):
    """One parameter set of the MISC variant of the 6-DOF SVC model (Inoue, Dang, Liu et al. 2025).

    The sensory and internal-model part is the "IN1" structure with first-order canals (no adaptation
    time constant); the output is the 0–10 misery scale MISC = u_f + u_s of an Oman–Hill style symptom
    stage with a slow path u_s = H/(β₂ s + 1)² and a fast path u_f = K·H·u_s/(β₁ s + 1)². Frozen; validated
    on construction.

    Attributes
    ----------
    K_a, K_w, K_wc, K_vc, K_ac, tau_s, tau_d_s
        As in :class:`SVCParams` (dimensionless gains ≥ 0, K_vc in 1/s > 0, τ and τ_d in s > 0); here
        τ_d is the time constant of the first-order canal ω_s = τ_d s/(τ_d s + 1)·ω.
    b_m_s2
        Hill-function constant b: the conflict |Δv| at which H = 1/2, m/s², > 0.
    beta1_s
        Time constant β₁ of the fast symptom path, s, > 0.
    beta2_s
        Time constant β₂ of the slow symptom path, s, > 0.
    K
        Gain of the fast path on H·u_s, dimensionless, ≥ 0 (0: MISC = u_s).
    name
        Label recorded in results (``"inoue2025_misc"``, ``"inoue2025_misc+b_m_s2=2.5"``, ``"custom"``).
    quantity
        ``"misc"`` (class attribute): results of these sets hold MISC (0–10 rating), not the MSI.
    """

    _ranges: ClassVar[Mapping[str, _Range]] = MappingProxyType(_MISC_RANGES)
    quantity: ClassVar[Literal["msi", "misc"]] = "misc"

    K_a: float
    K_w: float
    K_wc: float
    K_vc: float
    K_ac: float
    tau_s: float
    tau_d_s: float
    b_m_s2: float
    beta1_s: float
    beta2_s: float
    K: float
    name: str = "custom"


ModelParams: TypeAlias = SVCParams | MISCParams
"""A parameter set of either structure (MSI: :class:`SVCParams`, MISC: :class:`MISCParams`)."""


def _range_text(r: _Range) -> str:
    lo, lo_incl, hi, _, _ = r
    left = "[" if lo_incl else "("
    right = f"{hi:g}]" if hi is not None else "∞)"
    return f"{left}{lo:g}, {right}"


PARAMETER_RANGES: Mapping[str, _Range] = MappingProxyType(_RANGES)
"""MSI-set field → (lower bound, lower inclusive?, upper bound or None, unit, meaning)."""

MISC_PARAMETER_RANGES: Mapping[str, _Range] = MappingProxyType(_MISC_RANGES)
"""MISC-set field → (lower bound, lower inclusive?, upper bound or None, unit, meaning)."""


def ranges_of(params: ModelParams | type[ModelParams]) -> Mapping[str, _Range]:
    """The field ranges of a set's structure: :data:`PARAMETER_RANGES` or :data:`MISC_PARAMETER_RANGES`.

    >>> list(ranges_of(MISCParams))[-3:]
    ['beta1_s', 'beta2_s', 'K']
    """
    return params._ranges


def range_text(field: str, params: ModelParams | type[ModelParams] | None = None) -> str:
    """The valid range of a field as interval text, e.g. ``"(0, 100]"`` for ``P_pct`` (MSI sets; give
    ``params``, a set or its class, for the fields of another structure).

    >>> range_text("P_pct"), range_text("K_a"), range_text("K", MISCParams)
    ('(0, 100]', '[0, ∞)', '[0, ∞)')
    """
    return _range_text((_RANGES if params is None else ranges_of(params))[field])


def get_msi_params(params: str | ModelParams | Mapping[str, Any] = "wada2018", **overrides: Any) -> SVCParams:
    """:func:`get_params` for uses that need an MSI set (incidence in %): a MISC set is refused.

    >>> get_msi_params("inoue2023").name
    'inoue2023'
    """
    p = get_params(params, **overrides)
    if not isinstance(p, SVCParams):
        raise ParameterError(
            describe(
                "this needs an MSI parameter set",
                field="params",
                expected="a set predicting the MSI (incidence, %): "
                + ", ".join(repr(n) for n, q in _frozen_sets().items() if q.quantity == "msi"),
                found=f"{p.name!r}, which predicts {p.quantity!r}",
            )
        )
    return p


def _frozen_sets() -> Mapping[str, ModelParams]:
    common = {"K_vc": 5.0, "tau_d_s": 7.0, "tau_a_s": 190.0, "b_m_s2": 0.5, "tau_I_s": 720.0, "P_pct": 85.0}
    sets: dict[str, ModelParams] = {
        "wada2018": SVCParams(K_a=0.1, K_w=0.8, K_wc=5.0, K_ac=1.0, tau_s=5.0, name="wada2018", **common),
        "wada2018_driver": SVCParams(
            K_a=0.5, K_w=0.9, K_wc=5.0, K_ac=1.0, tau_s=5.0, name="wada2018_driver", **common
        ),
        "inoue2023": SVCParams(K_a=0.1, K_w=0.1, K_wc=10.0, K_ac=0.5, tau_s=2.0, name="inoue2023", **common),
        # Inoue, Dang, Liu et al. (2025), Exp Brain Res 243:108: the set averaged over participants
        "inoue2025_misc": MISCParams(
            K_a=0.1,
            K_w=0.1,
            K_wc=10.0,
            K_vc=5.0,
            K_ac=0.5,
            tau_s=2.0,
            tau_d_s=7.0,
            b_m_s2=1.9,
            beta1_s=23.9,
            beta2_s=277.0,
            K=5.97,
            name="inoue2025_misc",
        ),
    }
    return MappingProxyType(sets)


PARAMETER_SETS: Mapping[str, ModelParams] = _frozen_sets()
"""The named, frozen parameter sets (read-only mapping name → :class:`SVCParams` / :class:`MISCParams`;
``PARAMETER_SETS[name].quantity`` says whether a set predicts the MSI or MISC)."""

DEFAULT_PARAMS = "wada2018"

DRIVER_GAIN_SETS: Mapping[str, str] = MappingProxyType({"wada2018_driver": "wada2018"})
"""The driver-gain sets and the passive set each modifies (read-only mapping driver-gain set → passive
baseline). ``wada2018_driver`` is ``wada2018`` with the driver gains of Wada, Fujisawa & Doi (2018)
§4.2.3 (K_a = 0.5, K_w = 0.9): a model of a driver, who anticipates the car's motion, meant for drivers
only. Every other set (``wada2018``, ``inoue2023``, a user's set) is *passive*: a model of a person the
car moves. The statistics (``docs/stats.md``) compare drivers and passengers with the passive sets only
and a driver-gain set with its baseline for drivers only (the paper's §4.2.3)."""


def passive_baseline(name: str) -> str | None:
    """The passive set that the driver-gain set ``name`` modifies (:data:`DRIVER_GAIN_SETS`), or ``None``
    when ``name`` is a passive set.

    >>> passive_baseline("wada2018_driver"), passive_baseline("inoue2023")
    ('wada2018', None)
    """
    return DRIVER_GAIN_SETS.get(name)


def models_role(name: str, role: str, driver_gain_sets: Mapping[str, str] = DRIVER_GAIN_SETS) -> bool:
    """Whether the set ``name`` models a person in ``role``: a passive set models everyone, a driver-gain
    set (of ``driver_gain_sets``, default :data:`DRIVER_GAIN_SETS`) drivers only. The statistics' means
    (:func:`msdata.stats.cell_means`) and the reports use a set's MSI where it models the role.

    >>> models_role("wada2018_driver", "passenger"), models_role("wada2018_driver", "driver")
    (False, True)
    >>> models_role("wada2018", "passenger")
    True
    """
    return name not in driver_gain_sets or role == "driver"


def modelled_rows(
    name: str, roles: Iterable[object], driver_gain_sets: Mapping[str, str] = DRIVER_GAIN_SETS
) -> NDArray[np.bool_]:
    """:func:`models_role` for each of ``roles`` (a table's ``role`` column): the rows whose MSI of the
    set ``name`` the statistics' means and the reports use.

    >>> modelled_rows("wada2018_driver", ["driver", "passenger"]).tolist()
    [True, False]
    """
    return np.array([models_role(name, str(r), driver_gain_sets) for r in roles], dtype=bool)


_MSINames: TypeAlias = Literal["wada2018", "wada2018_driver", "inoue2023"]


@overload
def get_params(params: _MSINames | SVCParams = ..., **overrides: Any) -> SVCParams: ...
@overload
def get_params(params: Literal["inoue2025_misc"] | MISCParams, **overrides: Any) -> MISCParams: ...
@overload
def get_params(params: str | ModelParams | Mapping[str, Any], **overrides: Any) -> ModelParams: ...


def get_params(
    params: str | ModelParams | Mapping[str, Any] = DEFAULT_PARAMS, **overrides: Any
) -> ModelParams:
    """Resolve a parameter set: a known name, a parameter dataclass, or a mapping; then apply overrides.

    Parameters
    ----------
    params
        ``"wada2018"`` (default), ``"wada2018_driver"``, ``"inoue2023"`` (MSI sets),
        ``"inoue2025_misc"`` (the MISC set); or an :class:`SVCParams` / :class:`MISCParams`; or a
        mapping holding every field of :data:`PARAMETER_FIELDS` (an MSI set) or of
        :data:`MISC_PARAMETER_FIELDS` (a MISC set, recognised by ``beta1_s``, ``beta2_s`` or ``K``), and
        optionally ``name``.
    **overrides
        Single fields to change, e.g. ``K_a=0.5`` or ``b_m_s2=2.5`` (field names of that set's class).

    Returns
    -------
    SVCParams or MISCParams
        The resolved, validated, frozen set.

    Raises
    ------
    ParameterError
        Unknown set name (the message lists the known names), unknown or missing field, or a value out of
        range (the message names the parameter, its allowed range and the value).
    """
    if isinstance(params, SVCParams | MISCParams):
        base: ModelParams = params
    elif isinstance(params, str):
        if params not in PARAMETER_SETS:
            raise ParameterError(
                describe(
                    "unknown SVC parameter set",
                    field="params",
                    expected="one of " + ", ".join(repr(k) for k in PARAMETER_SETS),
                    found=repr(params),
                    fix="pass one of these names, an SVCParams or MISCParams, or a mapping of parameter "
                    "values",
                )
            )
        base = PARAMETER_SETS[params]
    elif isinstance(params, Mapping):
        base = _from_mapping(params)
    else:
        raise ParameterError(
            describe(
                "SVC parameters of an unsupported type",
                field="params",
                expected="a set name (str), an SVCParams or MISCParams, or a mapping",
                found=type(params).__name__,
            )
        )
    return base.replace(**overrides) if overrides else base


def _from_mapping(params: Mapping[str, Any]) -> ModelParams:
    """A set from a mapping of every field of one of the two classes (MISC if it has a MISC-only key)."""
    keys = set(params)
    cls: type[ModelParams] = (
        MISCParams if keys & (set(MISC_PARAMETER_FIELDS) - set(PARAMETER_FIELDS)) else SVCParams
    )
    fields = cls.fields()
    unknown = sorted(keys - set(fields) - {"name"})
    missing = [k for k in fields if k not in keys]
    if unknown or missing:
        raise ParameterError(
            describe(
                f"SVC parameter mapping does not match the parameters of a {cls.__name__} set",
                field="params",
                expected="exactly the keys " + ", ".join(fields) + " (and optionally name)",
                found=(f"unknown {unknown}" if unknown else "")
                + (" " if unknown and missing else "")
                + (f"missing {missing}" if missing else ""),
                fix="start from a named set and override single values instead, "
                "e.g. get_params('wada2018', K_a=0.5)",
            )
        )
    return cls(**{k: params[k] for k in fields}, name=str(params.get("name", "custom")))


MSI_PARAMETER_SETS: tuple[str, ...] = tuple(n for n, p in PARAMETER_SETS.items() if p.quantity == "msi")
"""Names of the sets predicting the MSI (incidence, %), in :data:`PARAMETER_SETS` order."""
