"""The JSBSim adapter: profiles, property validation, cached nodes (real JSBSim)."""

from __future__ import annotations

import pytest

from aftc_jsb.errors import AftcError
from aftc_jsb.plant.sim import Simulation, available_aircraft, load_profile


def test_profiles_for_our_and_stock_aircraft() -> None:
    assert {"cvf", "F4N", "A4"} <= set(available_aircraft())
    cvf = load_profile("cvf")
    assert cvf.input_names == ("de", "dc", "dp")
    assert load_profile("F4N").input_names == ("de", "dp")  # no lift-control surface


@pytest.mark.parametrize("name", ["cvf", "F4N", "A4"])
def test_loads_and_validates_every_profiled_property(name: str) -> None:
    sim = Simulation(name)
    for ch in sim.profile.inputs:
        for prop in (*ch.command, ch.position):
            assert sim.has(prop)


def test_unknown_aircraft_is_refused_with_the_list() -> None:
    with pytest.raises(AftcError, match="unknown aircraft 'B-52'.*available: .*cvf"):
        load_profile("B-52")


def test_misspelt_property_is_refused_and_not_created() -> None:
    sim = Simulation("cvf")
    with pytest.raises(AftcError, match="unknown JSBSim property 'fcs/elevatr-cmd-norm'"):
        sim.set("fcs/elevatr-cmd-norm", 0.1)
    assert not sim.has("fcs/elevatr-cmd-norm")


def test_read_only_property_and_non_finite_value_are_refused() -> None:
    sim = Simulation("cvf")
    with pytest.raises(AftcError, match="read-only"):
        sim.set("aero/alpha-deg", 3.0)
    with pytest.raises(AftcError, match="finite"):
        sim.set("fcs/aftc/de-cmd-deg", float("nan"))


def test_cached_node_reads_back_what_jsbsim_holds() -> None:
    sim = Simulation("cvf")
    handle = sim.prop("fcs/aftc/de-cmd-deg", writable=True)
    handle.set(1.25)
    assert sim.get("fcs/aftc/de-cmd-deg") == 1.25
    assert sim.prop("fcs/aftc/de-cmd-deg") is handle


def test_fault_layer_properties_exist_on_our_aircraft() -> None:
    sim = Simulation("cvf")
    for prefix in ("fcs/elevator/fault", "fcs/dlc/fault"):
        for leaf in ("rho", "sigma", "stuck-deg", "ref-deg"):
            assert sim.has(f"{prefix}/{leaf}")
    for leaf in ("rho", "sigma", "stuck-pct", "ref-pct"):
        assert sim.has(f"fcs/throttle/fault/{leaf}")
    for act in ("elevator", "dlc", "throttle"):
        for fail in ("fail_zero", "fail_hardover", "fail_stuck"):
            assert sim.has(f"fcs/{act}-actuator/malfunction/{fail}")
    assert sim.get("fcs/elevator/fault/rho") == 1.0
