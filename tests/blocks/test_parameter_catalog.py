"""The catalog of the nominal parameters (blocks/data/nominal.toml): one unit, one physical range,
one description and one source per key, which every block and the controller's design model take
their declarations from; a block may narrow a range with a stated reason, never widen it.

The expectations come from the file itself (read here with tomllib, not through blocks) and from
physics and MODEL.md section 10, not from the blocks' declarations."""
from __future__ import annotations

import importlib
import pkgutil
import tomllib

import pytest

import blocks.library
from blocks import Block, BlockError, Parameter, ParameterError
from blocks.library.control import ShiftController
from blocks.library.references import DesignModel
from blocks.parameters import NOMINAL_FILE, load_catalog, nominal_parameters

with NOMINAL_FILE.open("rb") as fh:
    RAW = {key: fields for section in tomllib.load(fh).values() for key, fields in section.items()}

#: catalog keys no block reads: the steady pressure of the charging KPIs (wetclutch.scenarios)
NOT_A_BLOCK_PARAMETER = {"system_pressure"}


def library_blocks() -> list[type[Block]]:
    """Every block class of blocks.library (all its modules imported)."""
    for info in pkgutil.iter_modules(blocks.library.__path__):
        importlib.import_module(f"blocks.library.{info.name}")
    found, todo = set(), [Block]
    while todo:
        for sub in todo.pop().__subclasses__():
            if sub not in found:
                found.add(sub)
                todo.append(sub)
    return sorted((c for c in found if c.__module__.startswith("blocks.library.")), key=lambda c: c.__qualname__)


def keyed_specs():
    """(block class, parameter name, spec) of every parameter declared with a catalog key."""
    return [(cls, name, spec) for cls in library_blocks()
            for name, spec in cls.parameter_specs.items() if spec.key is not None]


def test_every_keyed_block_parameter_has_the_catalog_unit_and_a_range_inside_it():
    specs = keyed_specs()
    assert {spec.key for _, _, spec in specs} == set(RAW) - NOT_A_BLOCK_PARAMETER
    wrong = []
    for cls, name, spec in specs:
        entry = RAW[spec.key]
        where = f"{cls.__qualname__}.{name} ({spec.key})"
        if spec.unit.name != entry["unit"]:
            wrong.append(f"{where}: unit {spec.unit.name}, catalog {entry['unit']}")
        if not entry["min"] <= spec.min <= spec.max <= entry["max"]:
            wrong.append(f"{where}: range [{spec.min}, {spec.max}] not inside [{entry['min']}, {entry['max']}]")
        if (spec.min, spec.max) != (entry["min"], entry["max"]) and not spec.reason.strip():
            wrong.append(f"{where}: narrowed without a reason")
    assert not wrong, "\n".join(wrong)


def test_blocks_sharing_a_key_share_its_unit_and_range_unless_a_reason_says_otherwise():
    """The finding of issue 15 (25 of the 64 keys with different ranges in different blocks)
    cannot come back silently: every unexplained declaration of a key is the catalog's."""
    ranges: dict[str, set] = {}
    for _, _, spec in keyed_specs():
        if not spec.reason:
            ranges.setdefault(spec.key, set()).add((spec.unit.name, spec.min, spec.max))
    assert {k: r for k, r in ranges.items() if len(r) > 1} == {}


def test_the_design_model_reads_parameters_declared_from_the_catalog():
    by_key = {spec.key: spec for spec in ShiftController.parameter_specs.values() if spec.key}
    assert set(DesignModel.KEYS) <= set(by_key)
    for key in DesignModel.KEYS:
        spec, entry = by_key[key], RAW[key]
        assert spec.unit.name == entry["unit"], key
        assert entry["min"] <= spec.min <= spec.max <= entry["max"], key
        assert (spec.min, spec.max) == (entry["min"], entry["max"]) or spec.reason.strip(), key
    # the plant blocks and the design model read the same nominal values
    model = ShiftController("c", nominal_parameters()).design_model
    assert model.beta == RAW["bulk_modulus"]["value"] and model.mu == RAW["friction_coefficient"]["value"]


def test_catalog_entries_are_complete_and_each_value_lies_in_its_range():
    for key, entry in RAW.items():
        assert set(entry) == {"symbol", "value", "unit", "min", "max", "description", "source", "range_basis"}, key
        assert entry["min"] <= entry["value"] <= entry["max"], key
        assert all(str(entry[f]).strip() for f in ("symbol", "description", "source", "range_basis")), key
    assert nominal_parameters() == {key: float(entry["value"]) for key, entry in RAW.items()}


def test_physical_ranges_follow_physics_and_model_md():
    positive_units = {"kg", "kg.m2", "m3", "m3/rev", "kg/m3"}   # masses, inertias, volumes, densities
    for key, entry in RAW.items():
        if entry["unit"] in positive_units:
            assert entry["min"] > 0.0, f"{key}: a {entry['unit']} quantity must be positive"
    for key in ("pump_volumetric_efficiency", "relief_discharge_coefficient"):
        assert 0.0 < RAW[key]["min"] and RAW[key]["max"] <= 1.0, key          # an efficiency, a Cd
    mu = RAW["friction_coefficient"]
    assert 0.0 < mu["min"] and mu["max"] <= 0.3          # wet (oil-lubricated) pairs, below dry friction
    assert RAW["teeth_ratio"]["min"] > 1.0                # M-2: a21 = -2/(k-1)
    assert RAW["drain_pressure"]["min"] >= -101325.0      # a gauge pressure is not below vacuum
    beta = RAW["bulk_modulus"]
    assert beta["max"] <= 2.5e9                           # air-free mineral oil, 1.4-2 GPa
    # ranges MODEL.md section 10 states for this design lie inside the physical ranges
    for key, lo, hi in (("bulk_modulus", 0.1e9, 0.7e9), ("supply_volume", 0.5e-3, 2e-3),
                        ("pump_displacement", 10e-6, 16e-6), ("pump_volumetric_efficiency", 0.85, 0.95),
                        ("piston_damping", 1e2, 1e4), ("motor_rotor_inertia", 0.2, 0.6),
                        ("ring_inertia", 0.05, 0.2)):
        assert RAW[key]["min"] <= lo and hi <= RAW[key]["max"], key


def test_a_block_may_narrow_a_range_with_a_reason():
    class Stiff(Block):
        bulk_modulus = Parameter(key="bulk_modulus", min=5.0e7, reason="test: no free air")
    spec = Stiff.parameter_specs["bulk_modulus"]
    assert (spec.min, spec.max, spec.unit.name) == (5.0e7, RAW["bulk_modulus"]["max"], "Pa")
    assert spec.reason == "test: no free air"
    assert Stiff("s", nominal_parameters()).bulk_modulus == 1.0e8
    with pytest.raises(ParameterError, match=r"block 's': parameter 'bulk_modulus' = 2e\+07 Pa is below its minimum 5e\+07"):
        Stiff("s", nominal_parameters(), bulk_modulus=2.0e7)


@pytest.mark.parametrize("declare, message", [
    (lambda: Parameter(key="bulk_modulus", min=1.0e6, reason="r"), r"'bulk_modulus': min 1e\+06 Pa lies outside .*never widen"),
    (lambda: Parameter(key="bulk_modulus", max=3.0e9, reason="r"), r"'bulk_modulus': max 3e\+09 Pa lies outside .*never widen"),
    (lambda: Parameter(key="bulk_modulus", min=5.0e7), r"'bulk_modulus': a narrowed range needs a reason"),
    (lambda: Parameter("Pa", key="bulk_modulus"), r"'bulk_modulus' declared with unit: these come from the catalog"),
    (lambda: Parameter(key="bulk_modulus", description="d"), r"declared with description"),
    (lambda: Parameter("Pa", 1.0, reason="r"), r"without a catalog key declared with a range reason"),
])
def test_widening_or_an_unexplained_range_is_refused_at_the_declaration(declare, message):
    with pytest.raises(BlockError, match=message):
        declare()


def test_an_unknown_key_is_refused_naming_it_and_the_file():
    with pytest.raises(ParameterError, match=r"nominal.toml: no key 'bulk_modulus_typo' in the catalog"):
        Parameter(key="bulk_modulus_typo")


ENTRY = ('symbol = "beta_e"\nvalue = {value}\nunit = "{unit}"\nmin = 1.0e7\nmax = 2.0e9\n'
         'description = "d"\nsource = "s"\n{extra}')


@pytest.mark.parametrize("value, unit, extra, message", [
    ("5.0e6", "Pa", 'range_basis = "r"\n', r"\[hydraulics.bulk_modulus\] value = 5e\+06 Pa lies outside its range \[1e\+07, 2e\+09\]"),
    ("1.0e8", "Pa", "", r"\[hydraulics.bulk_modulus\]: missing field\(s\) range_basis"),
    ("1.0e8", "Pa", 'range_basis = "r"\nmaxx = 1\n', r"\[hydraulics.bulk_modulus\]: unknown field\(s\) maxx"),
    ("1.0e8", "furlong", 'range_basis = "r"\n', r"\[hydraulics.bulk_modulus\] unit: "),
    ('"big"', "Pa", 'range_basis = "r"\n', r"\[hydraulics.bulk_modulus\] value = 'big' is not a finite number"),
])
def test_a_bad_catalog_file_is_one_line_naming_file_key_and_field(tmp_path, value, unit, extra, message):
    path = tmp_path / "catalog.toml"
    path.write_text("[hydraulics.bulk_modulus]\n" + ENTRY.format(value=value, unit=unit, extra=extra))
    with pytest.raises(ParameterError, match=message) as err:
        load_catalog(path)
    assert str(err.value).startswith(f"parameter file {path}: ") and "\n" not in str(err.value)
