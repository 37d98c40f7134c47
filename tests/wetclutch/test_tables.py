"""The application's tables agree with what they describe (issue 27, one table per fact): every
signal of wetclutch.signals is an output of the monolithic blocks and of the component FMUs it
names, in its unit; the components of wetclutch.models are the FMUs fmu.components builds and the
components of the systems wetclutch.systems writes; and the module layering holds (no
overrides/scenarios import circle)."""
import subprocess
import sys

import pytest

from blocks import Block, flatten, nominal_parameters
from fmu.components import COMPONENTS
from fmu.variables import output_spec
from wetclutch import models, signals, systems


def _fmu_output(component: str, variable: str):
    """The declaration of output ``variable`` of the component's model, as its FMU exposes it."""
    model = COMPONENTS[component].slave_class().build(nominal_parameters())
    if isinstance(model, Block):
        return model.output_specs.get(variable)
    return output_spec(model, variable) if variable in model.exposed_outputs else None


@pytest.mark.parametrize("scenario", list(models.COMPONENT_BLOCKS))
def test_every_monolithic_column_is_a_signal_of_the_scenario_system(scenario):
    flat = flatten(models.BUILDERS[scenario](nominal_parameters()), allow_external_inputs=True)
    columns = signals.monolithic_columns(scenario)
    # a subsystem's output (hydraulics.chamber_pressure) is an alias of its leaf's, as in the Result
    leaf_of = {col: flat.aliases.get(col, col) for col in columns.values()}
    assert columns and set(leaf_of.values()) <= set(flat.signal_names), set(leaf_of.values()) - set(flat.signal_names)
    # and the same unit as the signal table says
    units = {f"{leaf.path}.{port}": str(spec.unit) for leaf in flat.leaves for port, spec in leaf.block.output_specs.items()}
    assert {name: units[leaf_of[col]] for name, col in columns.items()} == \
        {name: signals.SIGNALS[name].unit for name in columns}


def test_every_cosimulation_column_is_an_output_of_its_fmu_in_the_signal_unit():
    for name, signal in signals.SIGNALS.items():
        for column in ((signal.cosim,) if isinstance(signal.cosim, str) else signal.cosim or ()):
            component, variable = column.split(".", 1)
            spec = _fmu_output(component, variable)
            assert spec is not None, f"{name}: {component} has no output {variable}"
            assert str(spec.unit) == signal.unit, f"{name}: {column} is in {spec.unit}, not {signal.unit}"


def test_the_scenarios_read_the_signals_their_kpis_need():
    from wetclutch import kpis
    assert set(kpis.DOWNSHIFT_COLUMNS) - {"time"} <= set(signals.cosim_columns("downshift"))
    assert set(kpis.DOWNSHIFT_COLUMNS) - {"time"} <= set(signals.monolithic_columns("downshift"))
    assert set(kpis.CHARGING_COLUMNS) - {"time"} <= set(signals.cosim_columns("charging"))
    assert set(kpis.CHARGING_COLUMNS) - {"time"} <= set(signals.monolithic_columns("charging"))


@pytest.mark.parametrize("scenario", list(models.COMPONENT_BLOCKS))
def test_the_components_are_the_fmus_and_the_system_files_components(scenario):
    made_of = models.COMPONENT_BLOCKS[scenario]
    assert set(made_of) <= set(COMPONENTS)
    assert [c.name for c in systems.structure(scenario).components] == list(made_of)
    children = models.BUILDERS[scenario](nominal_parameters()).children
    assert {b for blocks_ in made_of.values() for b in blocks_} <= set(children)
    assert {path.split(".", 1)[0] for path in models.SOURCES.get(scenario, {}).values()} <= set(children)


def test_the_downshift_uses_every_component_fmu():
    assert set(models.COMPONENT_BLOCKS["downshift"]) == set(COMPONENTS)


def test_no_import_circle_between_overrides_and_scenarios():
    """wetclutch.overrides imports neither wetclutch.scenarios nor anything that imports it, at
    import time or when it resolves a qualified name."""
    code = ("import sys; import wetclutch.overrides as o; o.resolve('downshift', {'hydraulics.bulk_modulus': 1e8});"
            "print('wetclutch.scenarios' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False"
