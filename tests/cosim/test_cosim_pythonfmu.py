"""FMUs made by pythonfmu drop in next to the C FMUs, and a component swaps by changing one source.

A small SI vehicle written with pythonfmu stands in for the project's Vehicle FMU (the FMU export
issue builds the real one): the same system runs with it and, after changing one ``source``, with
the C vehicle that declares rpm and km/h, the master converting on the way; libcosim agrees on the
same files (with the conversions made explicit, since libcosim does not convert units).
"""
import logging
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from cfmu_build import libcosim_run

from cosim import check_system, read_ssp, run
from cosim.ssp.system_model import SystemStructure

pytest.importorskip("pythonfmu")

VEHICLE_SI = textwrap.dedent('''
    from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


    class vehicle_si(Fmi2Slave):
        """Longitudinal vehicle in SI units: J2 domega/dt = T_ds - T_f / i0 (exact for a held torque)."""

        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.driveshaft_torque = 0.0
            self.driveshaft_speed = 0.0
            self.vehicle_speed = 0.0
            self.vehicle_mass = 15000.0
            self.wheel_radius = 0.478
            self.final_drive_ratio = 6.5
            self.road_load_torque = 760.0
            self.initial_vehicle_speed = 25.0 / 3.6
            self.outputs_in_initialization = True
            self.omega = 0.0
            self.register_variable(Real("driveshaft_torque", causality=Fmi2Causality.input))
            self.register_variable(Real("driveshaft_speed", causality=Fmi2Causality.output))
            self.register_variable(Real("vehicle_speed", causality=Fmi2Causality.output))
            for p in ("vehicle_mass", "wheel_radius", "final_drive_ratio", "road_load_torque",
                      "initial_vehicle_speed"):
                self.register_variable(Real(p, causality=Fmi2Causality.parameter,
                                            variability=Fmi2Variability.fixed))
            self.register_variable(Boolean("outputs_in_initialization", causality=Fmi2Causality.parameter,
                                           variability=Fmi2Variability.fixed))

        def _start(self):
            self.omega = self.initial_vehicle_speed * self.final_drive_ratio / self.wheel_radius
            self.driveshaft_speed = self.omega
            self.vehicle_speed = self.omega * self.wheel_radius / self.final_drive_ratio

        def enter_initialization_mode(self):
            if self.outputs_in_initialization:
                self._start()

        def exit_initialization_mode(self):
            self._start()

        def do_step(self, t, h):
            J2 = self.vehicle_mass * self.wheel_radius ** 2 / self.final_drive_ratio ** 2
            self.omega += (self.driveshaft_torque - self.road_load_torque / self.final_drive_ratio) / J2 * h
            self.driveshaft_speed = self.omega
            self.vehicle_speed = self.omega * self.wheel_radius / self.final_drive_ratio
            return True
''')

RECORD = ["Vehicle.driveshaft_speed", "Vehicle.vehicle_speed", "Cruise.torque"]


@pytest.fixture(scope="module")
def vehicle_si(tmp_path_factory):
    d = tmp_path_factory.mktemp("pythonfmu")
    (d / "vehicle_si.py").write_text(VEHICLE_SI)
    subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", str(d / "vehicle_si.py"), "-d", str(d)],
                   check=True, capture_output=True)
    return d / "vehicle_si.fmu"


def system(vehicle, cruise):
    s = SystemStructure(name="vehicle", start_time=0.0, stop_time=1.0, base_step=1e-3)
    s.add_component("Vehicle", vehicle)
    s.add_component("Cruise", cruise, step_size_hint=1e-2)
    s.connect("Vehicle.driveshaft_speed", "Cruise.shaft_speed")
    s.connect("Vehicle.vehicle_speed", "Cruise.vehicle_speed")
    s.connect("Cruise.torque", "Vehicle.driveshaft_torque")
    return s


def close(a, b, rtol):
    return np.all(np.abs(a - b) <= rtol * np.maximum(np.abs(a), np.abs(b)))


def test_pythonfmu_fmu_runs_like_in_libcosim(c_fmus, vehicle_si, tmp_path):
    system(vehicle_si, c_fmus["cruise"]).write_ssd(tmp_path / "si")
    ours = run(tmp_path / "si", record=RECORD)
    theirs, ok, _ = libcosim_run(tmp_path / "si", 1e-3, 1000, RECORD)
    assert ok
    for name in RECORD:
        t, v = theirs[name]
        idx = np.searchsorted(ours.time, np.array(t) - 1e-12)
        assert close(ours[name][idx], np.array(v), 1e-9), name


def test_swap_vehicle_by_changing_one_source(c_fmus, vehicle_si, tmp_path):
    system(vehicle_si, c_fmus["cruise"]).write_ssd(tmp_path / "si")
    si = run(tmp_path / "si", record=RECORD)
    # the same file with one source changed: the vendor vehicle in rpm and km/h
    text = (tmp_path / "si" / "SystemStructure.ssd").read_text()
    src = read_ssp(tmp_path / "si").component("Vehicle").source
    (tmp_path / "kmh").mkdir()
    (tmp_path / "kmh" / "SystemStructure.ssd").write_text(
        text.replace(f'source="{src}"', f'source="{c_fmus["vehicle_kmh"]}"'))
    swapped = read_ssp(tmp_path / "kmh")
    rep = check_system(swapped)
    assert [link.origin for link in rep.links] == ["units", "units", None]
    kmh = run(swapped, record=RECORD)
    assert close(kmh["Cruise.torque"], si["Cruise.torque"], 1e-12)
    assert close(kmh["Vehicle.driveshaft_speed"] * np.pi / 30, si["Vehicle.driveshaft_speed"], 1e-12)
    assert close(kmh["Vehicle.vehicle_speed"] / 3.6, si["Vehicle.vehicle_speed"], 1e-12)
    # libcosim on the same file with the conversions written out (cosim validate --write-fixed)
    rep.fixed_system().write_ssd(tmp_path / "kmh-fixed")
    theirs, ok, _ = libcosim_run(tmp_path / "kmh-fixed", 1e-3, 1000, ["Cruise.torque"])
    assert ok
    t, v = theirs["Cruise.torque"]
    idx = np.searchsorted(kmh.time, np.array(t) - 1e-12)
    assert close(kmh["Cruise.torque"][idx], np.array(v), 1e-9)


def test_outputs_set_only_on_exit_are_reported(c_fmus, vehicle_si, caplog):
    s = system(vehicle_si, c_fmus["cruise"])
    s.set_parameter("Vehicle.outputs_in_initialization", False)
    with caplog.at_level(logging.WARNING, logger="cosim"):
        r = run(s, stop_time=0.01)
    said = "outputs changed on leaving initialization mode: Vehicle.driveshaft_speed (0 -> 94.4328, on " \
        "fmi2ExitInitializationMode)"
    assert said in caplog.text
    assert any(said in w for w in r.info["initialization_warnings"])        # and in run.json
