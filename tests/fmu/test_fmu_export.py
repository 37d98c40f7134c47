"""FMU export (issue 3): model descriptions, validation, units, dependencies, FMU state and
bad input, for each of the five component FMUs built by fmu/build.py (session fixture
``built_fmus``), loaded through FMPy.

Statuses: pythonfmu 0.7's C layer alone would report a refused fmi2SetReal as fmi2OK (the
adapter logs an fmi2Error message naming the parameter instead of raising, because pythonfmu
turns an exception into fmi2Fatal and withholds the message) and a NaN input as fmi2Discard.
The C front end (fmu/shim/, packed by fmu/build.py as binaries/linux64/<id>.so) maps "an
error was logged during this call" to fmi2Error; the tests assert that it is packed.
"""
from __future__ import annotations

import math
import zipfile
from pathlib import Path

import numpy as np
import pytest

import pythonfmu
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from blocks import Block, SampledBlock, flatten, nominal_parameters, parse_unit
from blocks.library.control import ShiftController
from blocks.library.gearset import Gearset
from blocks.library.hydraulics import hydraulic_unit
from blocks.library.motor import Motor
from blocks.library.vehicle import Vehicle

import fmu_runs as fr

NAMES = fr.FMU_NAMES
FMI_DISCARD, FMI_ERROR = 2, 3
NEEDS_SHIM = "needs the C front end (status mapping)"


def model_of(name: str):
    """The block (or system) an FMU wraps, built from the library with the nominal set."""
    p = nominal_parameters()
    return {"HydraulicUnit": lambda: hydraulic_unit("HydraulicUnit", p), "Gearset": lambda: Gearset("Gearset", p),
            "Motor": lambda: Motor("Motor", p), "Vehicle": lambda: Vehicle("Vehicle", p),
            "ShiftController": lambda: ShiftController("ShiftController", p)}[name]()


def declared_feedthrough(name: str) -> dict[str, set[str]]:
    """{output: inputs it depends on directly} from the block's declarations: an Output's
    ``depends_on``; every input for a sampled block (its held outputs take the inputs at its
    sample instants); for a system, through its connections."""
    model = model_of(name)
    if isinstance(model, Block):
        if isinstance(model, SampledBlock):
            return {o: set(model.input_specs) for o in model.output_specs}
        return {o: set(spec.depends_on) for o, spec in model.output_specs.items()}
    flat = flatten(model, allow_external_inputs=True)
    out = {}
    for o in model.exposed_outputs:
        path = f"{model.name}.{o}"
        slot = flat.signal_names.index(flat.aliases.get(path, path))
        out[o] = flat.external_dependencies(slot)
    return out


def declared_ports(name: str) -> dict[str, tuple[str, str]]:
    """{port: (causality, unit)} as the block declares them."""
    model = model_of(name)
    out = {}
    for kind in ("input", "output"):
        for port in model.port_names(kind):
            out[port] = (kind, model.port_info(port, kind).unit.name)
    return out


def status_mapping_packed(path) -> bool:
    """True when the FMU's binary is not pythonfmu's export library as shipped, i.e. the C
    front end that maps a logged error to fmi2Error is packed in its place."""
    md = read_model_description(str(path))
    lib = f"binaries/linux64/{md.coSimulation.modelIdentifier}.so"
    export = Path(pythonfmu.__file__).parent / "resources" / "binaries" / "linux64" / "libpythonfmu-export.so"
    with zipfile.ZipFile(path) as z:
        return z.read(lib) != export.read_bytes()


def expect_status_mapping(request, path) -> None:
    assert status_mapping_packed(path), f"{path.name}: {NEEDS_SHIM}, but it carries pythonfmu's library as shipped"


@pytest.fixture(scope="module")
def descriptions(built_fmus):
    return {name: read_model_description(str(path)) for name, path in built_fmus.items()}


# ============================================================================ model description
def test_the_five_fmus_are_built(built_fmus):
    assert set(built_fmus) == set(NAMES)


@pytest.mark.parametrize("name", NAMES)
def test_fmpy_validate_fmu_reports_no_problem(name, built_fmus):
    assert validate_fmu(str(built_fmus[name])) == []


@pytest.mark.parametrize("name", NAMES)
def test_every_real_has_a_unit_from_the_unit_definitions(name, descriptions):
    md = descriptions[name]
    defined = {u.name: u for u in md.unitDefinitions}
    reals = [v for v in md.modelVariables if v.type == "Real"]
    assert reals
    missing = [v.name for v in reals if not v.unit]
    assert not missing, f"Reals without a unit: {missing}"
    undefined = sorted({v.unit for v in reals} - set(defined))
    assert not undefined, f"units not in UnitDefinitions: {undefined}"
    unused = sorted(set(defined) - {v.unit for v in reals})
    assert not unused, f"UnitDefinitions not used by any variable: {unused}"
    # each definition carries the SI base-unit exponents, factor and offset of its name
    for uname, unit in defined.items():
        parsed = parse_unit(uname)
        base = unit.baseUnit
        assert base is not None, uname
        got = {b: getattr(base, b) for b in ("kg", "m", "s", "A", "K", "mol", "cd", "rad") if getattr(base, b)}
        assert got == parsed.base_unit_exponents(), uname
        assert base.factor == pytest.approx(parsed.factor, rel=1e-15) and base.offset == parsed.offset, uname


@pytest.mark.parametrize("name", NAMES)
def test_ports_have_the_blocks_names_causalities_and_units(name, descriptions):
    md = descriptions[name]
    ports = {v.name: (v.causality, v.unit) for v in md.modelVariables if v.causality in ("input", "output")}
    assert ports == declared_ports(name)
    for v in md.modelVariables:
        if v.causality in ("input", "output"):
            assert v.variability == "continuous" and v.description, v.name
        if v.causality == "output":
            assert v.initial == "calculated", v.name


@pytest.mark.parametrize("name", NAMES)
def test_parameters_carry_the_declared_unit_and_range(name, descriptions):
    """Each block parameter is an FMI parameter (named by its nominal key) with the block's
    unit, its start value from the nominal set and a range within the declared one (the
    intersection when several blocks share the key)."""
    md = descriptions[name]
    params = {v.name: v for v in md.modelVariables if v.causality == "parameter"}
    model = model_of(name)
    flat = flatten(model, allow_external_inputs=True)
    seen = set()
    for leaf in flat.leaves:
        rel = leaf.path.split(".", 1)[1] if "." in leaf.path else ""
        for pname, spec in leaf.block.parameter_specs.items():
            fmi_name = spec.key or (pname if isinstance(model, Block) else f"{rel}.{pname}")
            assert fmi_name in params, f"{leaf.path}.{pname} is not exported"
            v = params[fmi_name]
            seen.add(fmi_name)
            assert v.unit == spec.unit.name, fmi_name
            assert float(v.start) == getattr(leaf.block, pname), fmi_name
            if not spec.tunable:
                assert v.variability == "fixed", fmi_name
            elif isinstance(model, Block):
                assert v.variability == "tunable", fmi_name
            # (to 16 digits: the exact round trip is the next test)
            if spec.min is not None:
                assert v.min is not None and float(v.min) >= spec.min * (1 - 1e-15 * np.sign(spec.min)), fmi_name
            if spec.max is not None:
                assert v.max is not None and float(v.max) <= spec.max * (1 + 1e-15 * np.sign(spec.max)), fmi_name
    extra = set(params) - seen
    if flat.n_states:
        assert extra == {"solver_relative_tolerance"}
        assert params["solver_relative_tolerance"].unit == "1"
    else:
        assert extra == set()


def test_bounds_in_the_model_description_round_trip_exactly(descriptions):
    """Each parameter's min/max in the modelDescription parse back to exactly the declared
    bound (the tightest one when blocks share the key)."""
    inexact = []
    for name in NAMES:
        model = model_of(name)
        params = {v.name: v for v in descriptions[name].modelVariables if v.causality == "parameter"}
        bounds: dict[tuple[str, str], float] = {}
        for leaf in flatten(model, allow_external_inputs=True).leaves:
            rel = leaf.path.split(".", 1)[1] if "." in leaf.path else ""
            for pname, spec in leaf.block.parameter_specs.items():
                fmi_name = spec.key or (pname if isinstance(model, Block) else f"{rel}.{pname}")
                if spec.min is not None:
                    bounds[(fmi_name, "min")] = max(spec.min, bounds.get((fmi_name, "min"), -math.inf))
                if spec.max is not None:
                    bounds[(fmi_name, "max")] = min(spec.max, bounds.get((fmi_name, "max"), math.inf))
        for (fmi_name, bound), declared in bounds.items():
            written = getattr(params[fmi_name], bound)
            if float(written) != declared:
                inexact.append((name, fmi_name, bound, written, repr(declared)))
    assert not inexact, inexact


@pytest.mark.parametrize("name", NAMES)
def test_capabilities_and_default_experiment(name, descriptions):
    md = descriptions[name]
    cs = md.coSimulation
    assert cs.modelIdentifier == name and md.modelName == name
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    assert cs.canHandleVariableCommunicationStepSize
    # the sampled ShiftController steps at its 1 ms period (fmu/sampling.py), the others at 0.1 ms
    assert float(md.defaultExperiment.stepSize) == pytest.approx(1e-3 if name == "ShiftController" else 1e-4)
    assert md.description


# ============================================================================ dependencies
@pytest.mark.parametrize("name", NAMES)
def test_model_structure_dependencies_equal_the_declared_feedthrough(name, descriptions):
    """Both ways: every dependency ModelStructure lists is declared by the block, and every
    declared feedthrough is listed (an output with none has an empty list, not a missing
    attribute, which would mean 'depends on everything')."""
    md = descriptions[name]
    declared = declared_feedthrough(name)
    listed = {o.variable.name: o.dependencies for o in md.outputs}
    assert list(listed) == [v.name for v in md.modelVariables if v.causality == "output"]
    assert set(listed) == set(declared)
    for out, deps in listed.items():
        assert deps is not None, f"{out}: dependencies attribute missing"
        names = {d.name for d in deps}
        assert all(d.causality == "input" for d in deps), out
        assert names <= declared[out], f"{out} lists undeclared {sorted(names - declared[out])}"
        assert declared[out] <= names, f"{out} misses declared {sorted(declared[out] - names)}"
    # InitialUnknowns: every output, depending on its inputs and (at most) the parameters
    initial = {u.variable.name: {d.name for d in (u.dependencies or [])} for u in md.initialUnknowns}
    params = {v.name for v in md.modelVariables if v.causality == "parameter"}
    assert set(initial) == set(declared)
    for out, deps in initial.items():
        assert declared[out] <= deps <= declared[out] | params, out


PORTS_DOC = Path(__file__).resolve().parents[2] / "docs" / "ports.md"


def documented_ports() -> dict[str, dict[str, tuple[str, str, set[str] | str]]]:
    """{FMU: {port: (causality, unit, dependencies)}} from the tables of docs/ports.md
    ("all" for "all inputs (at sample instants)")."""
    out: dict[str, dict] = {}
    section = None
    for line in PORTS_DOC.read_text().splitlines():
        if line.startswith("## "):
            section = line[3:].strip()
            continue
        if section in NAMES and line.startswith("| `"):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            port, causality, unit, deps = cells[0].strip("`"), cells[1], cells[2], cells[3]
            parsed = "all" if deps.startswith("all inputs") else {d.strip().strip("`") for d in deps.split(",") if d.strip()}
            out.setdefault(section, {})[port] = (causality, unit, parsed)
    return out


@pytest.mark.parametrize("name", NAMES)
def test_docs_ports_md_lists_every_port(name, descriptions):
    """docs/ports.md documents every port with the FMU's causality, unit and dependencies."""
    md = descriptions[name]
    inputs = {v.name for v in md.modelVariables if v.causality == "input"}
    deps = {o.variable.name: {d.name for d in o.dependencies} for o in md.outputs}
    want = {}
    for v in md.modelVariables:
        if v.causality in ("input", "output"):
            d = deps.get(v.name, set())
            want[v.name] = (v.causality, v.unit, "all" if d and d == inputs and name == "ShiftController" else d)
    got = documented_ports().get(name, {})
    assert got == want


#: probe states [s] for the feedthrough behaviour (multiples of fmu_runs.STATE_EVERY)
PROBES = {"Gearset": (0.0, 0.05, 0.3, 0.55, 0.7),   # clutch locked; clutch slips with load; both
          # slip (clutch unloaded); brake slips; brake locked
          "Motor": (0.0, 0.3), "Vehicle": (0.0, 0.55),
          "HydraulicUnit": (0.1, 0.5),
          "ShiftController": (0.0, 0.05, 0.3, 0.55, 0.7)}   # one per phase a0, a, b, c, d


def _probe(built_fmus, reference, name, t, step, advance=0):
    """Restore the state at t of the full run into a fresh instance, step ``advance`` times
    on the recorded inputs, and return (instance, the recorded inputs at that time)."""
    run_step = 1e-3 if name == "HydraulicUnit" else 1e-4
    state = fr.state_at(built_fmus, reference, name, t, run_step)
    inst = fr.FmpyInstance(built_fmus[name], "probe")
    k = round(t / step)
    u = fr.recorded_inputs(reference, name, step, advance, k0=k)
    names = list(u)
    inst.initialize(0.0, {n: u[n][0] for n in names})
    s = inst.fmu.deSerializeFMUstate(state)
    inst.fmu.setFMUstate(s)
    inst.fmu.freeFMUstate(s)
    for j in range(advance):
        inst.set({n: u[n][j] for n in names})
        inst.fmu.doStep((k + j) * step, step)
    return inst, {n: float(u[n][advance]) for n in names}


def _changes(inst, values, outs):
    """{input: set of outputs that change when only that input is perturbed (no step)}."""
    inst.set(values)
    y0 = np.array(inst.get(outs))
    changed = {}
    for n, v in values.items():
        delta = 1e-3 * max(abs(v), 1.0) + 1e-6
        inst.set({**values, n: v + delta})
        y1 = np.array(inst.get(outs))
        changed[n] = {o for o, a, b in zip(outs, y0, y1) if a.tobytes() != b.tobytes()}
        inst.set(values)
        again = np.array(inst.get(outs))
        assert again.tobytes() == y0.tobytes(), f"outputs not restored after perturbing {n}"
    return changed


@pytest.mark.parametrize("name", ["Gearset", "Motor", "Vehicle", "HydraulicUnit"])
def test_direct_feedthrough_behaves_as_the_dependencies_say(name, built_fmus, downshift_reference, descriptions):
    """Perturbing an input without stepping changes an output only if ModelStructure lists
    it; and each listed (output, input) pair does change it in at least one probe state."""
    md = descriptions[name]
    listed = {o.variable.name: {d.name for d in o.dependencies} for o in md.outputs}
    outs = list(listed)
    seen: dict[tuple[str, str], bool] = {(o, i): False for o, deps in listed.items() for i in deps}
    for t in PROBES[name]:
        inst, values = _probe(built_fmus, downshift_reference, name, t, 1e-4)
        with inst:
            changed = _changes(inst, values, outs)
        for i, outputs in changed.items():
            undeclared = {o for o in outputs if i not in listed[o]}
            assert not undeclared, f"t = {t}: {i} changes {sorted(undeclared)} without a listed dependency"
            for o in outputs:
                seen[(o, i)] = True
    never = sorted(pair for pair, hit in seen.items() if not hit)
    assert not never, f"listed dependencies with no effect in any probe state: {never}"


def test_shift_controller_outputs_depend_on_inputs_only_at_sample_instants(built_fmus, downshift_reference):
    """The controller's outputs list every input (it samples them); between its 1 ms sample
    instants its held outputs do not react to any input, at an instant they do, and every
    input acts at some instant (the output-shaft acceleration only at the start of (c),
    0.505 s, where it enters the M-19 reference)."""
    outs = fr.output_names(built_fmus["ShiftController"])
    reacting = set()
    for t, advance in [(t, 0) for t in PROBES["ShiftController"]] + [(0.5, 50)]:
        inst, values = _probe(built_fmus, downshift_reference, "ShiftController", t, 1e-4, advance + 1)
        with inst:   # 0.1 ms after a sample instant
            assert all(not o for o in _changes(inst, values, outs).values()), t
        inst, values = _probe(built_fmus, downshift_reference, "ShiftController", t, 1e-4, advance)
        with inst:   # a sample instant: the outputs are sampled again with the new inputs
            changed = _changes(inst, values, outs)
        reacting |= {i for i, o in changed.items() if o}
        if t in (0.05, 0.55):   # phases (a) and (c): the speed law uses the motor speed
            assert {"duty_cycle", "sliding_variable"} <= changed["motor_speed"], t
    assert reacting == set(fr.INPUTS["ShiftController"])


# ============================================================================ FMU state
#: (FMU, communication step, warm-start time from its full run, t1, t2) [s]; each window holds an event
STATE_CASES = [("HydraulicUnit", 1e-4, 0.48, 0.486, 0.488),     # brake pack contact at ~0.4865 s
               ("Gearset", 1e-4, 0.58, 0.589, 0.592),           # brake lock at ~0.5904 s
               ("ShiftController", 1e-4, 0.14, 0.145, 0.1465),  # sample and phase (b) at 0.145 s
               ("Motor", 1e-4, 0.0, 0.003, 0.006),
               ("Vehicle", 1e-4, 0.58, 0.589, 0.592)]


def _drive(inst, reference, name, step, k_from, k_to, outs):
    """Steps k_from -> k_to: at each t_k set the recorded inputs, read the outputs, step;
    returns the rows (bytes of the float64 outputs) and the final serialized state."""
    rows = fr.drive_recorded(inst, reference, name, step, k_from, k_to, outs)
    s = inst.fmu.getFMUstate()
    final = bytes(inst.fmu.serializeFMUstate(s))
    inst.fmu.freeFMUstate(s)
    return rows, final


def _warm_instance(built_fmus, reference, name, t_start, step):
    run_step = 1e-3 if name == "HydraulicUnit" else 1e-4
    inst = fr.FmpyInstance(built_fmus[name], "state")
    u0 = fr.recorded_inputs(reference, name, step, 0, k0=round(t_start / step))
    inst.initialize(0.0, {n: v[0] for n, v in u0.items()})
    if t_start > 0.0:
        s = inst.fmu.deSerializeFMUstate(fr.state_at(built_fmus, reference, name, t_start, run_step))
        inst.fmu.setFMUstate(s)
        inst.fmu.freeFMUstate(s)
    return inst


@pytest.mark.parametrize("name, step, t0, t1, t2", STATE_CASES, ids=[c[0] for c in STATE_CASES])
def test_state_restore_repeats_the_steps_bit_for_bit(name, step, t0, t1, t2, built_fmus, downshift_reference):
    """fmi2GetFMUstate at t1 (after the inputs at t1 were set and the outputs read), step to
    t2; fmi2SetFMUstate, step to t2 again: identical outputs and final state, bit for bit.
    The same after fmi2SerializeFMUstate / fmi2DeSerializeFMUstate, into the same instance
    and into a fresh one."""
    ref = downshift_reference
    outs = fr.output_names(built_fmus[name])
    k0, k1, k2 = (round(t / step) for t in (t0, t1, t2))
    with _warm_instance(built_fmus, ref, name, t0, step) as inst:
        _drive(inst, ref, name, step, k0, k1 - 1, outs)
        inst.fmu.doStep((k1 - 1) * step, step)
        u1 = fr.recorded_inputs(ref, name, step, 0, k0=k1)
        inst.set({n: v[0] for n, v in u1.items()})
        inst.get(outs)
        saved = inst.fmu.getFMUstate()
        serialized = bytes(inst.fmu.serializeFMUstate(saved))
        first, final1 = _drive(inst, ref, name, step, k1, k2, outs)
        assert len(set(first)) > 1, "the outputs do not change over the window"
        inst.fmu.setFMUstate(saved)
        again, final2 = _drive(inst, ref, name, step, k1, k2, outs)
        assert again == first and final2 == final1
        restored = inst.fmu.deSerializeFMUstate(serialized)
        inst.fmu.setFMUstate(restored)
        inst.fmu.freeFMUstate(restored)
        third, final3 = _drive(inst, ref, name, step, k1, k2, outs)
        assert third == first and final3 == final1
        inst.fmu.freeFMUstate(saved)
        assert not inst.errors()
    with fr.FmpyInstance(built_fmus[name], "fresh") as fresh:
        fresh.initialize(0.0)
        s = fresh.fmu.deSerializeFMUstate(serialized)
        fresh.fmu.setFMUstate(s)
        fresh.fmu.freeFMUstate(s)
        fourth, final4 = _drive(fresh, ref, name, step, k1, k2, outs)
        assert fourth == first and final4 == final1


# ============================================================================ bad input
#: the FMI 2.0 logger's message is a printf format; a host written with ctypes (FMPy) cannot
#: read C varargs, so a message passed as format "%s" plus the text reaches it as "%s"
VARARG_MESSAGE = "%s"
SHIM_LOGGER_BUG = ("the front end must pass each message text itself as the format (every '%' doubled): "
                   "FMPy's ctypes logger cannot read varargs and would receive the literal \"%s\"")


def readable(request, messages) -> list:
    """The error messages, as an FMPy host receives them (the text, not a vararg format)."""
    errors = [m for m in messages if m.status >= FMI_ERROR]
    assert not any(m.message == VARARG_MESSAGE for m in errors), SHIM_LOGGER_BUG
    return errors


def _limits(md):
    """(parameter, bound, out-of-range value) for every declared min and max."""
    out = []
    for v in md.modelVariables:
        if v.causality != "parameter":
            continue
        for bound, value in (("min", v.min), ("max", v.max)):
            if value is not None:
                x = float(value)
                out.append((v.name, bound, x - (abs(x) + 1.0) if bound == "min" else x + (abs(x) + 1.0)))
    return out


def _try_set(inst, param, value):
    """setReal one parameter: (status, messages logged during the call)."""
    n0 = len(inst.messages)
    status = 0
    try:
        inst.set({param: value})
    except FMICallException as exc:
        status = exc.status
    return status, inst.messages[n0:]


@pytest.mark.parametrize("name", NAMES)
def test_out_of_range_parameter_is_refused_and_not_applied(name, built_fmus, descriptions):
    """For every parameter bound: the value is not applied, the fmi2SetReal call is refused
    (fmi2Error with the C front end; fmi2OK with an fmi2Error log message from pythonfmu's
    layer alone) and the FMU goes on. Checked before initialization, in initialization mode
    and, for the tunable parameters, while stepping; a fixed parameter is refused while
    stepping even inside its range."""
    md = descriptions[name]
    limits = _limits(md)
    assert limits
    tunable = {v.name for v in md.modelVariables if v.variability == "tunable"}
    fixed = [v for v in md.modelVariables if v.causality == "parameter" and v.variability == "fixed"]
    with fr.FmpyInstance(built_fmus[name], "bad") as inst:
        def refused(param, value):
            before = inst.get([param])[0]
            status, messages = _try_set(inst, param, value)
            assert status in (0, FMI_ERROR), (param, value, status)
            assert any(m.status == FMI_ERROR for m in messages), f"{param} = {value}: no error logged"
            assert inst.get([param])[0] == before, f"{param} = {value} was applied"

        param, _, value = limits[0]                    # instantiated (FMI 2.0: no reads yet)
        status, messages = _try_set(inst, param, value)
        assert status in (0, FMI_ERROR) and any(m.status == FMI_ERROR for m in messages), (param, value)
        inst.fmu.setupExperiment(startTime=0.0)
        inst.fmu.enterInitializationMode()
        assert inst.get([param])[0] == float(inst.variables[param].start), f"{param} = {value} was applied"
        for param, _, value in limits:                 # initialization mode
            refused(param, value)
        inst.fmu.exitInitializationMode()
        inst.fmu.doStep(0.0, 1e-4)
        for param, _, value in limits:                 # stepping
            if param in tunable:
                refused(param, value)
        if fixed:                                      # a fixed parameter, inside its range
            start = float(fixed[0].start)
            refused(fixed[0].name, start * 1.01 if start else 1e-3)
        inst.fmu.doStep(1e-4, 1e-4)                    # and the FMU still steps


def test_refused_shared_parameter_is_not_partly_applied(built_fmus):
    """A value inside min/max that a block's own consistency check refuses is refused as a
    whole: piston_outer_radius (used by the chamber and the piston) just above the inner
    radius leaves the piston no pressure area."""
    with fr.FmpyInstance(built_fmus["HydraulicUnit"], "shared") as inst:
        inst.fmu.setupExperiment(startTime=0.0)
        inst.fmu.enterInitializationMode()
        before = inst.get(["piston_outer_radius"])[0]
        _, messages = _try_set(inst, "piston_outer_radius", 0.0895)
        assert any(m.status == FMI_ERROR for m in messages)
        assert inst.get(["piston_outer_radius"])[0] == before
        inst.fmu.exitInitializationMode()
        got = _steps_at_full_duty(inst)
    with fr.FmpyInstance(built_fmus["HydraulicUnit"], "clean") as clean:   # never saw the value
        clean.initialize(0.0)
        assert _steps_at_full_duty(clean) == got


def _steps_at_full_duty(inst, n=10, h=1e-3):
    rows = []
    for k in range(n):
        inst.set({"duty_cycle": 1.0})
        inst.fmu.doStep(k * h, h)
        rows.append(np.array(inst.get(["chamber_pressure", "piston_position"])).tobytes())
    return rows


@pytest.mark.parametrize("name", NAMES)
def test_out_of_range_log_message_names_the_parameter_and_value(name, built_fmus, descriptions, request):
    """The log message of a refused value names the FMI variable the importer set and quotes
    the value, as an FMPy host receives it."""
    md = descriptions[name]
    unnamed = []
    with fr.FmpyInstance(built_fmus[name], "bad") as inst:
        inst.fmu.setupExperiment(startTime=0.0)
        inst.fmu.enterInitializationMode()
        for param, bound, value in _limits(md):
            _, messages = _try_set(inst, param, value)
            errors = readable(request, messages)
            if not any((f"'{param}'" in m.message or f"{param} =" in m.message) and f"{value:g}" in m.message
                       for m in errors):
                unnamed.append((param, bound, [m.message for m in errors]))
    assert not unnamed, unnamed


@pytest.mark.parametrize("name", NAMES)
def test_out_of_range_parameter_returns_fmi2Error(name, built_fmus, descriptions, request):
    """Required: fmi2SetReal of a parameter outside its min/max returns fmi2Error."""
    expect_status_mapping(request, built_fmus[name])
    for param, _, value in _limits(descriptions[name])[:2]:
        with fr.FmpyInstance(built_fmus[name], "bad") as inst:
            inst.fmu.setupExperiment(startTime=0.0)
            inst.fmu.enterInitializationMode()
            status, _ = _try_set(inst, param, value)
            assert status == FMI_ERROR, (param, value, status)


def _nan_step(path, port):
    """Initialize, step once with finite inputs, then step with ``port`` = NaN; returns
    (status of that doStep, 0 for fmi2OK/fmi2Warning; messages logged during it)."""
    with fr.FmpyInstance(path, "nan") as inst:
        inst.initialize(0.0)
        inputs = [v.name for v in inst.model_description.modelVariables if v.causality == "input"]
        inst.set({n: 1.0 for n in inputs})
        inst.fmu.doStep(0.0, 1e-4)
        inst.set({port: math.nan})
        n0 = len(inst.messages)
        status = 0
        try:
            inst.fmu.doStep(1e-4, 1e-4)
        except FMICallException as exc:
            status = exc.status
        return status, inst.messages[n0:]


def _inputs(md):
    return [v.name for v in md.modelVariables if v.causality == "input"]


@pytest.mark.parametrize("name", NAMES)
def test_nan_input_fails_the_step_without_a_crash(name, built_fmus, descriptions):
    """For every input: doStep with a NaN input fails with a status below fmi2Fatal
    (fmi2Discard from pythonfmu's layer, fmi2Error with the C front end) and an error log;
    the process and the FMU survive (terminate, free, and a new instance steps)."""
    for port in _inputs(descriptions[name]):
        status, messages = _nan_step(built_fmus[name], port)
        assert status in (FMI_DISCARD, FMI_ERROR), (port, status)
        assert any(m.status == FMI_ERROR for m in messages), port
    with fr.FmpyInstance(built_fmus[name], "after") as inst:
        inst.initialize(0.0, {n: 1.0 for n in _inputs(descriptions[name])})
        inst.fmu.doStep(0.0, 1e-4)


@pytest.mark.parametrize("name", NAMES)
def test_nan_input_log_message_names_the_input(name, built_fmus, descriptions, request):
    unnamed = []
    for port in _inputs(descriptions[name]):
        _, messages = _nan_step(built_fmus[name], port)
        errors = readable(request, messages)
        if not any(port in m.message and "not finite" in m.message for m in errors):
            unnamed.append((port, [m.message for m in errors]))
    assert not unnamed, unnamed


@pytest.mark.parametrize("name", NAMES)
def test_nan_input_returns_fmi2Error(name, built_fmus, descriptions, request):
    """Required: doStep with a NaN input returns fmi2Error."""
    expect_status_mapping(request, built_fmus[name])
    for port in _inputs(descriptions[name]):
        status, _ = _nan_step(built_fmus[name], port)
        assert status == FMI_ERROR, (port, status)


@pytest.mark.parametrize("name", ["Motor", "Vehicle"])
def test_in_range_parameter_is_applied(name, built_fmus):
    """A valid value set in initialization mode is applied (the refusals above are not a
    setter that ignores everything)."""
    param, port_in, port_out = {"Motor": ("rated_power", "speed", "torque"),
                                "Vehicle": ("road_load_torque", "driveshaft_torque", "driveshaft_acceleration")}[name]
    results = []
    for factor in (1.0, 0.5):
        with fr.FmpyInstance(built_fmus[name], "ok") as inst:
            inst.fmu.setupExperiment(startTime=0.0)
            inst.fmu.enterInitializationMode()
            nominal = inst.get([param])[0]
            inst.set({param: nominal * factor, port_in: 200.0})
            inst.fmu.exitInitializationMode()
            assert inst.get([param])[0] == nominal * factor
            results.append(inst.get([port_out])[0])
            assert not inst.errors()
    assert results[0] != results[1]
