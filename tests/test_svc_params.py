"""SVC parameter sets: the frozen published values and validation of user sets and overrides."""

from __future__ import annotations

import dataclasses
import math

import pytest

from msdata.errors import ParameterError
from msdata.svc import MISC_PARAMETER_FIELDS, PARAMETER_FIELDS, PARAMETER_SETS, SVCParams, get_params


def test_named_sets_hold_the_published_values() -> None:
    # Wada, Fujisawa & Doi (2018) Table 1 (τ_I = 12 min), its driver gains (4.2.3), Inoue et al. (2023)
    table = {
        "wada2018": (0.1, 0.8, 5, 5, 1.0, 5, 7, 190, 0.5, 720, 85),
        "wada2018_driver": (0.5, 0.9, 5, 5, 1.0, 5, 7, 190, 0.5, 720, 85),
        "inoue2023": (0.1, 0.1, 10, 5, 0.5, 2, 7, 190, 0.5, 720, 85),
    }
    # Inoue, Dang, Liu et al. (2025), Exp Brain Res 243:108, the averaged set (MISC model)
    misc_table = {"inoue2025_misc": (0.1, 0.1, 10, 5, 0.5, 2, 7, 1.9, 23.9, 277, 5.97)}
    assert set(PARAMETER_SETS) == set(table) | set(misc_table)
    for tab, names, quantity in (
        (table, PARAMETER_FIELDS, "msi"),
        (misc_table, MISC_PARAMETER_FIELDS, "misc"),
    ):
        for name, values in tab.items():
            p = PARAMETER_SETS[name]
            assert p.name == name
            assert p.quantity == quantity
            assert tuple(getattr(p, k) for k in names) == tuple(float(v) for v in values)


def test_sets_are_frozen_and_read_only() -> None:
    p = PARAMETER_SETS["wada2018"]
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.K_a = 0.5  # type: ignore[misc]
    with pytest.raises(TypeError):
        PARAMETER_SETS["mine"] = p  # type: ignore[index]


def test_overrides_and_user_sets() -> None:
    p = get_params("inoue2023", tau_s=3.0, K_a=0.2)
    assert (p.tau_s, p.K_a, p.K_w) == (3.0, 0.2, 0.1)
    assert p.name.startswith("inoue2023+")
    assert PARAMETER_SETS["inoue2023"].tau_s == 2.0  # the named set is untouched
    mine = dict(PARAMETER_SETS["wada2018"].to_dict(), name="mine", b_m_s2=0.7)
    q = get_params(mine)
    assert q.b_m_s2 == 0.7 and q.name == "mine"
    assert get_params(q) is q
    assert get_params(q, K_vc=2.0).K_vc == 2.0


def test_unknown_set_lists_the_known_names() -> None:
    with pytest.raises(ParameterError) as err:
        get_params("wada2019")
    msg = str(err.value)
    for name in PARAMETER_SETS:
        assert repr(name) in msg
    assert "'wada2019'" in msg


@pytest.mark.parametrize(
    ("field", "value", "expected"),
    [
        ("b_m_s2", 0.0, "(0, ∞)"),
        ("b_m_s2", -0.5, "(0, ∞)"),
        ("tau_s", -5.0, "(0, ∞)"),
        ("tau_d_s", 0.0, "(0, ∞)"),
        ("tau_a_s", math.nan, "(0, ∞)"),
        ("tau_I_s", math.inf, "(0, ∞)"),
        ("K_vc", 0.0, "(0, ∞)"),
        ("K_vc", -1.0, "(0, ∞)"),
        ("K_a", -0.1, "[0, ∞)"),
        ("K_wc", math.nan, "[0, ∞)"),
        ("P_pct", 120.0, "(0, 100]"),
    ],
)
def test_invalid_values_name_parameter_range_and_value(field: str, value: float, expected: str) -> None:
    with pytest.raises(ParameterError) as err:
        get_params("wada2018", **{field: value})
    msg = str(err.value)
    assert field in msg
    assert expected in msg
    assert repr(float(value)) in msg


def test_non_numbers_unknown_and_missing_fields() -> None:
    with pytest.raises(ParameterError, match="K_a"):
        get_params("wada2018", K_a="0.1")
    with pytest.raises(ParameterError, match="unknown SVC parameter"):
        get_params("wada2018", K_x=1.0)
    with pytest.raises(ParameterError, match="missing"):
        get_params({"K_a": 0.1})
    with pytest.raises(ParameterError, match="unsupported type"):
        get_params(42)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="tau_s"):
        SVCParams(**{**PARAMETER_SETS["wada2018"].to_dict(), "tau_s": -1.0})
