"""One override model for both engines (issue 14 item 1, wetclutch.overrides): a --set name means
the same parameters in the monolithic model and in the co-simulation, or is refused before a run."""
import json

import pytest

from blocks import ParameterError, nominal_parameters
from wetclutch import cli, overrides, reference_cache, scenarios


def _set(system, path):
    """The value of ``path`` = ``block.sub.parameter`` in a built monolithic system."""
    *blocks, name = path.split(".")
    node = system
    for b in blocks:
        node = node.children[b]
    return getattr(node, name)


@pytest.mark.parametrize("name,cosim,monolithic", [
    # a plant override: the hydraulics' oil (chamber and supply line), not the design model
    ("HydraulicUnit.bulk_modulus", {"HydraulicUnit.bulk_modulus"},
     {"hydraulics.chamber.bulk_modulus", "hydraulics.supply.bulk_modulus"}),
    ("hydraulics.bulk_modulus", {"HydraulicUnit.bulk_modulus"},
     {"hydraulics.chamber.bulk_modulus", "hydraulics.supply.bulk_modulus"}),
    # the controller's design model only (the --help example)
    ("controller.bulk_modulus", {"ShiftController.bulk_modulus"}, {"controller.bulk_modulus"}),
    ("ShiftController.bulk_modulus", {"ShiftController.bulk_modulus"}, {"controller.bulk_modulus"}),
    # a block's own name for a parameter with a nominal key, and one without a key
    ("hydraulics.valve.flow_area", {"HydraulicUnit.valve_flow_area"}, {"hydraulics.valve.flow_area"}),
    ("controller.speed_boundary_layer", {"ShiftController.speed_boundary_layer"},
     {"controller.speed_boundary_layer"}),
    # one monolithic block for two components
    ("driveline.wheel_radius", {"Gearset.wheel_radius", "Vehicle.wheel_radius"}, {"driveline.wheel_radius"}),
    ("Vehicle.vehicle_mass", {"Vehicle.vehicle_mass"}, {"driveline.vehicle_mass"}),
    ("Motor.torque_max", {"Motor.torque_max"}, {"motor.torque_max"}),
])
def test_a_name_means_the_same_in_both_engines(name, cosim, monolithic):
    resolved = overrides.resolve("downshift", {name: 0.123})
    assert set(resolved.cosim) == cosim
    assert {str(t) for t in resolved.blocks} == monolithic
    assert resolved.parameters == nominal_parameters()          # no nominal key changed


def test_the_built_system_has_the_values_and_the_rest_nominal():
    system, _ = scenarios.build("downshift", {"HydraulicUnit.bulk_modulus": 1.2e8, "driveline.vehicle_mass": 1500.0})
    assert _set(system, "hydraulics.chamber.bulk_modulus") == 1.2e8
    assert _set(system, "hydraulics.supply.bulk_modulus") == 1.2e8
    assert _set(system, "controller.bulk_modulus") == 1.0e8
    assert _set(system, "driveline.vehicle_mass") == 1500.0
    assert _set(system, "controller.vehicle_mass") == nominal_parameters()["vehicle_mass"]


def test_a_nominal_key_sets_every_user_and_a_qualified_name_wins():
    system, params = scenarios.build("downshift", {"bulk_modulus": 1.3e8, "controller.bulk_modulus": 0.9e8})
    assert params["bulk_modulus"] == 1.3e8
    assert _set(system, "hydraulics.chamber.bulk_modulus") == 1.3e8
    assert _set(system, "controller.bulk_modulus") == 0.9e8
    assert overrides.for_cosim("downshift", {"bulk_modulus": 1.3e8, "controller.bulk_modulus": 0.9e8}) == \
        {"bulk_modulus": 1.3e8, "ShiftController.bulk_modulus": 0.9e8}


def test_shared_driveline_parameters_need_both_components():
    with pytest.raises(ParameterError, match=r"one block 'driveline' for Gearset and Vehicle.*Vehicle\.wheel_radius"):
        overrides.resolve("downshift", {"Gearset.wheel_radius": 0.3}).blocks
    with pytest.raises(ParameterError, match="set Vehicle.wheel_radius to the same value"):
        overrides.resolve("downshift", {"Gearset.wheel_radius": 0.3, "Vehicle.wheel_radius": 0.31}).blocks
    values = overrides.resolve("downshift", {"Gearset.wheel_radius": 0.3, "Vehicle.wheel_radius": 0.3}).blocks
    assert {str(t): v for t, v in values.items()} == {"driveline.wheel_radius": 0.3}


@pytest.mark.parametrize("scenario,name,message", [
    ("downshift", "Hydraulics.bulk_modulus", r"no component or block 'Hydraulics' in the downshift scenario "
                                             r"\(components: ShiftController, HydraulicUnit, Gearset, Vehicle, Motor; "
                                             r"monolithic blocks: controller, driveline, hydraulics, hydraulics.chamber"),
    ("downshift", "Gearset.vehicle_mass", "component 'Gearset' has no parameter 'vehicle_mass'"),
    ("downshift", "hydraulics.piston.nope", "no block under 'hydraulics.piston' has a parameter 'nope'"),
    ("downshift", "bulk_modulu", "--set bulk_modulu: not a key of the nominal set"),
    ("charging", "ShiftController.bulk_modulus", r"no component or block 'ShiftController' in the charging "
                                                 r"scenario \(components: HydraulicUnit;"),
])
def test_unknown_names_are_refused_in_one_line(scenario, name, message):
    with pytest.raises(ParameterError, match=message) as exc:      # by both engines: resolve refuses it
        overrides.resolve(scenario, {name: 1.0})
    assert "\n" not in str(exc.value)


def test_names_without_an_equivalent_in_the_cosimulation():
    with pytest.raises(ParameterError, match=r"no co-simulated equivalent: the HydraulicUnit FMU's bulk_modulus also "
                                             r"sets hydraulics.supply.bulk_modulus"):
        overrides.for_cosim("downshift", {"hydraulics.chamber.bulk_modulus": 1.2e8})
    with pytest.raises(ParameterError, match="duty.value is in no FMU of the charging system"):
        overrides.for_cosim("charging", {"duty.value": 0.5})
    # the monolithic engine takes both
    assert overrides.resolve("downshift", {"hydraulics.chamber.bulk_modulus": 1.2e8}).blocks
    assert overrides.resolve("charging", {"duty.value": 0.5}).blocks


def test_names_of_the_same_meaning_share_a_cached_reference():
    key = reference_cache.reference_key
    assert key("downshift", {"HydraulicUnit.bulk_modulus": 1.2e8}) == key("downshift", {"hydraulics.bulk_modulus": 1.2e8})
    assert key("downshift", {"driveline.wheel_radius": 0.3}) == \
        key("downshift", {"Gearset.wheel_radius": 0.3, "Vehicle.wheel_radius": 0.3})
    assert key("downshift", {"HydraulicUnit.bulk_modulus": 1.2e8}) != key("downshift", {"bulk_modulus": 1.2e8})


@pytest.mark.slow      # a whole co-simulated downshift (and its reference, when the session has not run it yet)
def test_the_readme_example_runs_in_both_engines(built_fmus, tmp_path, monkeypatch):
    """wetclutch downshift --set HydraulicUnit.bulk_modulus=1.2e8: the co-simulation gives the
    HydraulicUnit FMU the value (not the controller), the reference is the monolithic run with
    the hydraulics' oil changed, kpis.json is written. The command's reference cache is an empty
    folder, so it asks for the monolithic run: the model it asks for is built and checked here, and
    the run it gets is the session's reference of the same key (the one the README's command takes
    from the session's reference cache, tests/wetclutch/test_documented_commands_wetclutch.py),
    not the same monolithic run once more (wetclutch.reference_cache: its cost)."""
    given = {"HydraulicUnit.bulk_modulus": 1.2e8}
    session_reference = reference_cache.load_or_run("downshift", given)[0]
    monkeypatch.setattr(reference_cache, "CACHE_DIR", tmp_path / "cache")
    seen = []

    def reference(overrides_, **kw):
        system, _ = scenarios.build("downshift", overrides_)
        seen.append((_set(system, "hydraulics.chamber.bulk_modulus"), _set(system, "controller.bulk_modulus"),
                     reference_cache.reference_key("downshift", overrides_) ==
                     reference_cache.reference_key("downshift", given), kw))
        return session_reference

    monkeypatch.setitem(scenarios.SCENARIOS, "downshift", reference)
    out = tmp_path / "run"
    fmu_dir = str(next(iter(built_fmus.values())).parent)
    assert cli.main(["downshift", "--quiet", "--no-plots", "--fmu-dir", fmu_dir, "--output", str(out),
                     "--set", "HydraulicUnit.bulk_modulus=1.2e8"]) == 0
    assert seen == [(1.2e8, 1.0e8, True, {})]    # the oil's, not the controller's; the same run as the session's
    parameters = json.loads((out / "run.json").read_text())["parameters"]
    assert float(parameters["HydraulicUnit.bulk_modulus"]) == 1.2e8
    assert not any(k.startswith("ShiftController.") for k in parameters)
    payload = json.loads((out / "kpis.json").read_text())
    assert payload["run"]["status"] == "ok" and payload["run"]["reference_from_cache"] is False
    assert payload["kpis"]["shift_duration_s"] > 0
