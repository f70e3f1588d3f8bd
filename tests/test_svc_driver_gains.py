"""The registry of driver-gain parameter sets (msdata.svc.DRIVER_GAIN_SETS) against the paper: the
driver gains of Wada, Fujisawa & Doi (2018) §4.2.3 are K_a = 0.5, K_w = 0.9 on top of Table 1."""

from __future__ import annotations

import dataclasses

import pytest

from msdata.svc import DRIVER_GAIN_SETS, PARAMETER_SETS, passive_baseline


def test_the_driver_gain_set_is_its_baseline_with_the_papers_driver_gains() -> None:
    assert dict(DRIVER_GAIN_SETS) == {"wada2018_driver": "wada2018"}
    driver, base = PARAMETER_SETS["wada2018_driver"], PARAMETER_SETS["wada2018"]
    differ = {
        f.name: (getattr(driver, f.name), getattr(base, f.name))
        for f in dataclasses.fields(driver)
        if f.name != "name" and getattr(driver, f.name) != getattr(base, f.name)
    }
    assert differ == {"K_a": (0.5, 0.1), "K_w": (0.9, 0.8)}


def test_every_other_set_is_passive_and_the_registry_is_read_only() -> None:
    for name in PARAMETER_SETS:
        expected = "wada2018" if name == "wada2018_driver" else None
        assert passive_baseline(name) == expected
    for baseline in DRIVER_GAIN_SETS.values():
        assert baseline in PARAMETER_SETS and passive_baseline(baseline) is None
    assert passive_baseline("my_fitted_set") is None
    with pytest.raises(TypeError):
        DRIVER_GAIN_SETS["x"] = "wada2018"  # type: ignore[index]
