"""siunits: the one units table of blocks and cosim, against SI definitions, FMI 2.0 BaseUnits
and the units the project's FMUs declare; and its packing into the FMUs."""
import math
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import pytest

import blocks.units
import cosim.fmi.units
import siunits
from siunits import IncompatibleUnitsError, UnitError, conversion, parse_unit

ROOT = Path(__file__).resolve().parents[2]

#: FMI 2.0 BaseUnit (exponents, factor) of every unit the project's FMUs declare, by hand from the
#: SI definitions (rad is a base unit in FMI 2.0)
FMI_BASE_UNITS = {
    "1": ({}, 1.0), "s": ({"s": 1}, 1.0), "1/s": ({"s": -1}, 1.0), "1/s2": ({"s": -2}, 1.0),
    "kg": ({"kg": 1}, 1.0), "m": ({"m": 1}, 1.0), "m2": ({"m": 2}, 1.0), "m3": ({"m": 3}, 1.0),
    "kg.m2": ({"kg": 1, "m": 2}, 1.0), "kg/m3": ({"kg": 1, "m": -3}, 1.0),
    "m/s": ({"m": 1, "s": -1}, 1.0), "m/s2": ({"m": 1, "s": -2}, 1.0), "m/s3": ({"m": 1, "s": -3}, 1.0),
    "rad": ({"rad": 1}, 1.0), "rad/s": ({"s": -1, "rad": 1}, 1.0), "rad/s2": ({"s": -2, "rad": 1}, 1.0),
    "rad/s3": ({"s": -3, "rad": 1}, 1.0),
    "N": ({"kg": 1, "m": 1, "s": -2}, 1.0), "N/m": ({"kg": 1, "s": -2}, 1.0),
    "N.s/m": ({"kg": 1, "s": -1}, 1.0), "Pa": ({"kg": 1, "m": -1, "s": -2}, 1.0),
    "J": ({"kg": 1, "m": 2, "s": -2}, 1.0), "N.m": ({"kg": 1, "m": 2, "s": -2}, 1.0),
    "W": ({"kg": 1, "m": 2, "s": -3}, 1.0), "N.m/s": ({"kg": 1, "m": 2, "s": -3}, 1.0),
    "m3/rev": ({"m": 3, "rad": -1}, 0.15915494309189535),       # 1 / (2 pi)
    "rev/s": ({"s": -1, "rad": 1}, 6.283185307179586),          # 2 pi
    "rpm": ({"s": -1, "rad": 1}, 0.10471975511965977),          # 2 pi / 60
    "km/h": ({"m": 1, "s": -1}, 0.2777777777777778),            # 1 / 3.6
}


@pytest.mark.parametrize("name", sorted(FMI_BASE_UNITS))
def test_fmi_base_units_of_the_declared_units(name):
    exponents, factor = FMI_BASE_UNITS[name]
    unit = parse_unit(name)
    assert unit.base_unit_exponents() == exponents
    assert unit.factor == pytest.approx(factor, rel=1e-15) and unit.offset == 0.0


def _base_units(xml_text: str) -> dict:
    """{unit name: (exponents, factor, offset)} of a modelDescription's UnitDefinitions."""
    out = {}
    for u in ElementTree.fromstring(xml_text).iter("Unit"):
        attrs = dict(u.find("BaseUnit").attrib)
        factor, offset = float(attrs.pop("factor", 1.0)), float(attrs.pop("offset", 0.0))
        out[u.get("name")] = ({k: int(v) for k, v in attrs.items()}, factor, offset)
    return out


def _assert_parsed_as(definitions: dict) -> None:
    for name, (exponents, factor, offset) in definitions.items():
        unit = parse_unit(name)
        assert (unit.base_unit_exponents(), unit.offset) == (exponents, offset), name
        assert unit.factor == pytest.approx(factor, rel=1e-15), name


def test_the_hand_written_vendor_fmu_agrees():
    """The C vehicle's modelDescription, written by hand, not from this table."""
    definitions = _base_units((ROOT / "fmu/vendor/vehicle_kmh/modelDescription.xml").read_text())
    assert {"rpm", "km/h", "m/s"} <= set(definitions)
    _assert_parsed_as(definitions)


def test_every_unit_the_built_fmus_declare_is_in_the_fmi_table(built_fmus):
    for path in built_fmus.values():
        with zipfile.ZipFile(path) as z:
            definitions = _base_units(z.read("modelDescription.xml").decode())
        assert set(definitions) <= set(FMI_BASE_UNITS), path.name
        for name, (exponents, factor, offset) in definitions.items():
            assert exponents == FMI_BASE_UNITS[name][0] and offset == 0.0, (path.name, name)
            assert factor == pytest.approx(FMI_BASE_UNITS[name][1], rel=1e-15), (path.name, name)


@pytest.mark.parametrize("src,dst,factor,offset", [
    ("t", "kg", 1e3, 0.0), ("t", "g", 1e6, 0.0),                 # tonne
    ("us", "s", 1e-6, 0.0), ("us", "ms", 1e-3, 0.0),            # microsecond
    ("%", "1", 0.01, 0.0),
    ("kW.h", "J", 3.6e6, 0.0), ("bar", "kPa", 100.0, 0.0), ("MPa", "N/mm2", 1.0, 0.0),
    ("rev", "deg", 360.0, 0.0), ("deg", "rad", math.pi / 180, 0.0), ("rpm", "rev/s", 1 / 60, 0.0),
    ("km/h", "m/s", 1 / 3.6, 0.0), ("kph", "m/s", 1 / 3.6, 0.0), ("L/min", "m3/s", 1 / 60000, 0.0),
    ("cm", "mm", 10.0, 0.0), ("kN.mm", "N.m", 1.0, 0.0), ("h", "min", 60.0, 0.0),
    ("degC", "K", 1.0, 273.15), ("K", "degC", 1.0, -273.15),
])
def test_known_conversion_factors(src, dst, factor, offset):
    f, o = parse_unit(src).conversion_to(parse_unit(dst))
    assert f == pytest.approx(factor, rel=1e-15) and o == pytest.approx(offset, abs=1e-12)


@pytest.mark.parametrize("text,exponents", [
    ("V", {"kg": 1, "m": 2, "s": -3, "A": -1}), ("W/A", {"kg": 1, "m": 2, "s": -3, "A": -1}),
    ("V.A", {"kg": 1, "m": 2, "s": -3}), ("J/s", {"kg": 1, "m": 2, "s": -3}),
    ("Pa.m2", {"kg": 1, "m": 1, "s": -2}), ("Hz", {"s": -1}), ("%", {}), ("t", {"kg": 1}),
    ("us", {"s": 1}), ("mol/L", {"m": -3, "mol": 1}), ("cd", {"cd": 1}), ("kg.m2.s-2", {"kg": 1, "m": 2, "s": -2}),
])
def test_dimension_exponents(text, exponents):
    assert parse_unit(text).base_unit_exponents() == exponents


def test_hz_is_not_rad_per_second():
    """rad is an FMI 2.0 base unit: a frequency does not convert into an angular speed."""
    with pytest.raises(IncompatibleUnitsError, match=r"'Hz' \(s-1\) and 'rad/s' \(s-1.rad\) have different"):
        conversion(parse_unit("Hz"), parse_unit("rad/s"))


@pytest.mark.parametrize("module", [blocks.units, cosim.fmi.units], ids=["blocks", "cosim"])
@pytest.mark.parametrize("text,exponents,factor", [
    ("%", {}, 0.01), ("V", {"kg": 1, "m": 2, "s": -3, "A": -1}, 1.0), ("t", {"kg": 1}, 1e3),
    ("us", {"s": 1}, 1e-6),
])
def test_blocks_and_cosim_read_the_disputed_units_alike(module, text, exponents, factor):
    unit = module.parse_unit(text)
    assert unit.base_unit_exponents() == exponents and unit.factor == factor and unit.offset == 0.0


def test_blocks_and_cosim_share_one_table():
    assert blocks.units.parse_unit is cosim.fmi.units.parse_unit is siunits.parse_unit
    assert blocks.units.Unit is cosim.fmi.units.Unit and blocks.units.UnitError is cosim.fmi.units.UnitError


@pytest.mark.parametrize("text", ["", "-", "1", " 1 "])
def test_dimensionless_spellings(text):
    unit = parse_unit(text)
    assert unit.dimensionless and (unit.factor, unit.offset, unit.name) == (1.0, 0.0, text)


@pytest.mark.parametrize("text,why", [
    ("1/degC", "affine unit 'degC'"), ("degC2", "affine unit 'degC'"), ("degC.m", "affine unit 'degC'"),
    ("N..m", "empty factor"), ("m.", "empty factor"), ("/s", "a unit on each side"), ("m/", "a unit on each side"),
    ("m/s/s", "at most one '/'"), ("furlong/s", "unknown unit 'furlong'"), ("12", "unknown unit '12'"),
])
def test_malformed_units_are_refused_in_one_line(text, why):
    with pytest.raises(UnitError, match=why) as err:
        blocks.units.parse_unit(text)
    assert str(err.value).startswith(f"unit {text!r}: ") and "\n" not in str(err.value)


def test_siunits_imports_nothing_of_the_project():
    code = ("import sys, siunits\n"
            "bad = [m for m in sys.modules if m.split('.')[0] in ('blocks', 'fmu', 'cosim', 'wetclutch')]\n"
            "assert not bad, bad\n")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


def test_the_fmus_carry_siunits_and_import_it_from_their_resources(built_fmus, tmp_path):
    with zipfile.ZipFile(built_fmus["Gearset"]) as z:
        z.extractall(tmp_path / "unzipped")
    resources = tmp_path / "unzipped" / "resources"
    code = (f"import sys; sys.path.insert(0, {str(resources)!r})\n"
            "import blocks.units, siunits\n"
            "print(siunits.__file__); print(blocks.units.parse_unit('V').factor)\n")
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True,
                         check=True).stdout.split("\n")
    assert out[0] == str(resources / "siunits" / "__init__.py") and out[1] == "1.0"


def test_the_source_digest_covers_siunits(tmp_path, monkeypatch):
    from fmu import build as fmu_build
    copy = {name: tmp_path / name for name in fmu_build.PACKAGES}
    for name, source in fmu_build.PACKAGES.items():
        shutil.copytree(source, copy[name], ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(fmu_build, "PACKAGES", copy)
    before = fmu_build.sources_digest()
    table = copy["siunits"] / "table.py"
    table.write_text(table.read_text().replace('"bar": (_PRESSURE, 1e5, 0.0)', '"bar": (_PRESSURE, 1.1e5, 0.0)'))
    assert "1.1e5" in table.read_text() and fmu_build.sources_digest() != before
