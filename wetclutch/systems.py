"""The SSP systems of the study (``systems/<name>/SystemStructure.ssd``) and how they are made.

* ``downshift``: ShiftController, HydraulicUnit, Gearset, Motor and Vehicle connected as in
  ARCHITECTURE.md (the co-simulated downshift), the controller at 1 ms, the others at the base
  step;
* ``charging``: the HydraulicUnit alone with its duty cycle bound to 1 (the bench step test);
* ``downshift-native-vehicle``: ``downshift`` with our Vehicle replaced by a vendor's C vehicle
  FMU that declares ``driveshaft_speed`` in rpm and ``vehicle_speed`` in km/h; the master
  converts by the declared units (one ``source`` differs, nothing else);
* ``downshift-standalone``: ``downshift`` on the standalone FMUs (no Python in them, issue 26:
  ``build_fmu.py --standalone``, ``build/fmus-standalone/``), for the tools that have no Python;
* ``downshift-me-vehicle``: ``downshift`` with our Vehicle as an FMI 2.0 Model Exchange FMU
  (``build/fmus/me/Vehicle.fmu``, SSP ``implementation="ModelExchange"``), integrated by the
  master between communication points (CVODE) inside the algebraic loop with the Gearset.

Each carries the settings it is meant to be run with (:data:`RUN_SETTINGS`, the ``wc:RunSettings``
annotation of :mod:`cosim.run_settings`), so ``cosim run``, ``cosim sweep`` and the Python API run
it as ``wetclutch downshift`` does.

The files refer to the FMUs in ``build/fmus/`` by relative paths, so they run from the
checkout in our master and in libcosim (``CosimExecution.from_ssp_file``). The ``wetclutch``
command builds and finds its FMUs in :data:`FMU_DIR`: ``build/fmus/`` of the checkout, or
``$WETCLUTCH_BUILD_DIR/fmus`` when that variable is set (the tests set it to a temporary folder,
so that they leave the checkout's FMUs and reference cache alone). They are written by
:func:`write_systems` (``wetclutch systems``), and a test checks the committed files are what
it writes.
"""
from __future__ import annotations

import os
from pathlib import Path

from cosim import SystemStructure

from . import models

PROJECT_ROOT = Path(__file__).resolve().parents[1]
SYSTEMS_DIR = PROJECT_ROOT / "systems"
#: the FMU folder the committed SSD files refer to (by relative paths): build/fmus of the checkout
CHECKOUT_FMU_DIR = PROJECT_ROOT / "build" / "fmus"
#: the environment variable that moves the build folder (also read by build_fmu.py)
BUILD_DIR_ENV = "WETCLUTCH_BUILD_DIR"
#: the build folder of the wetclutch command (its FMUs, the reference cache): $WETCLUTCH_BUILD_DIR,
#: else build/ of the checkout
BUILD_DIR = Path(os.environ.get(BUILD_DIR_ENV) or PROJECT_ROOT / "build")
FMU_DIR = BUILD_DIR / "fmus"
#: the vendor vehicle FMU of the native-vehicle system (built by fmu.build from fmu/vendor/vehicle_kmh)
NATIVE_VEHICLE_FMU = "vehicle_kmh.fmu"
#: the subfolder of the FMU folder that holds the Model Exchange builds (fmu.build, interface "me")
ME_SUBDIR = "me"
#: the subfolder of the FMU folder that holds the FMI 3.0 builds (fmu.fmi3.build)
FMI3_SUBDIR = "fmi3"
#: the folder of the standalone FMUs, beside the FMU folder (fmu.standalone.build's layout)
STANDALONE_DIRNAME = "fmus-standalone"
#: the components of the mixed FMI 2.0 / 3.0 downshift that are FMI 3.0 FMUs (the Gearset-Vehicle
#: feedthrough loop and the hydraulic forces then cross versions in both directions)
MIXED_FMI3 = ("HydraulicUnit", "Vehicle")

NAMES = ("downshift", "charging", "downshift-native-vehicle", "downshift-me-vehicle", "downshift-fmi3",
         "downshift-fmi3-mixed", "downshift-standalone")
#: the components of the downshift (:data:`wetclutch.models.COMPONENT_BLOCKS`, the FMUs of
#: :data:`fmu.components.COMPONENTS`), in the order of the system file
COMPONENT_NAMES = tuple(models.COMPONENT_BLOCKS["downshift"])
BASE_STEP = 1e-4
CONTROLLER_PERIOD = 1e-3
#: how the systems are meant to be run (their wc:RunSettings, docs/accuracy.md says why): Jacobi with
#: zero-order hold and the feedthrough refresh, so that the 1 ms controller samples the plant of its
#: sample instant and the Gearset-Vehicle loop through the output acceleration is solved
RUN_SETTINGS = {"algorithm": "jacobi", "extrapolation": "hold", "feedthrough": "refresh"}


def _fmu(fmu_dir: Path, name: str) -> Path:
    return Path(fmu_dir) / f"{name}.fmu"


def uses_standalone(name: str) -> bool:
    """Whether system ``name`` runs on the standalone FMUs (the folder :func:`standalone_dir`)."""
    return name.endswith("-standalone")


def standalone_dir(fmu_dir: Path = FMU_DIR) -> Path:
    """The standalone FMU folder that belongs to the FMU folder ``fmu_dir`` (beside it)."""
    return Path(fmu_dir).parent / STANDALONE_DIRNAME


def uses_fmi3(name: str) -> bool:
    """Whether system ``name`` has FMI 3.0 components (their FMUs are built only then)."""
    return "fmi3" in name


def downshift_structure(fmu_dir: Path = FMU_DIR, vehicle: Path | None = None,
                        name: str = "downshift", fmi3: tuple[str, ...] = ()) -> SystemStructure:
    """The co-simulated downshift (connection table of ARCHITECTURE.md); ``fmi3``: the components
    taken as FMI 3.0 FMUs (from ``fmu_dir/fmi3``)."""
    def fmu(comp: str) -> Path:
        return _fmu(Path(fmu_dir) / FMI3_SUBDIR, comp) if comp in fmi3 else _fmu(fmu_dir, comp)

    s = SystemStructure(name=name, start_time=0.0, stop_time=1.5, base_step=BASE_STEP, run_settings=dict(RUN_SETTINGS))
    for comp in COMPONENT_NAMES:
        s.add_component(comp, vehicle if comp == "Vehicle" and vehicle else fmu(comp),
                        step_size_hint=CONTROLLER_PERIOD if comp == "ShiftController" else None)
    c = s.connect
    c("ShiftController.duty_cycle", "HydraulicUnit.duty_cycle")
    for v in ("clutch_normal_force", "brake_normal_force"):
        c(f"HydraulicUnit.{v}", f"Gearset.{v}")
    for v in ("chamber_pressure", "supply_pressure", "piston_position", "piston_velocity"):
        c(f"HydraulicUnit.{v}", f"ShiftController.{v}")
    for src, dst in (("motor_speed", "speed"), ("motor_acceleration", "acceleration")):
        c(f"Gearset.{src}", f"Motor.{dst}")
        c(f"Gearset.{src}", f"ShiftController.{src}")
    c("Motor.torque", "Gearset.motor_torque")
    c("Motor.torque", "ShiftController.motor_torque")
    c("Motor.torque_rate", "ShiftController.motor_torque_rate")
    c("Gearset.output_torque", "Vehicle.driveshaft_torque")
    for src, dst in (("driveshaft_speed", "output_speed"), ("driveshaft_acceleration", "output_acceleration")):
        c(f"Vehicle.{src}", f"Gearset.{dst}")
    # the controller compares motor and output speed: both from the Gearset, so that they belong to
    # the same instant under plain exchange too (docs/model-notes.md, the driveline split)
    for src, dst in (("output_shaft_speed", "output_speed"), ("output_shaft_acceleration", "output_acceleration")):
        c(f"Gearset.{src}", f"ShiftController.{dst}")
    return s


def charging_structure(fmu_dir: Path = FMU_DIR) -> SystemStructure:
    """The bench step test: the hydraulic unit alone, duty cycle 1 from rest."""
    s = SystemStructure(name="charging", start_time=0.0, stop_time=0.4, base_step=BASE_STEP,
                        run_settings=dict(RUN_SETTINGS))
    (comp,) = models.COMPONENT_BLOCKS["charging"]
    s.add_component(comp, _fmu(fmu_dir, comp), parameters={"duty_cycle": 1.0})
    return s


def structure(name: str, fmu_dir: Path = FMU_DIR) -> SystemStructure:
    if name == "downshift":
        return downshift_structure(fmu_dir)
    if name == "charging":
        return charging_structure(fmu_dir)
    if name == "downshift-native-vehicle":
        return downshift_structure(fmu_dir, Path(fmu_dir) / NATIVE_VEHICLE_FMU, name=name)
    if name == "downshift-me-vehicle":
        s = downshift_structure(fmu_dir, Path(fmu_dir) / ME_SUBDIR / "Vehicle.fmu", name=name)
        s.component("Vehicle").implementation = "ModelExchange"
        return s
    if name == "downshift-fmi3":
        return downshift_structure(fmu_dir, name=name, fmi3=COMPONENT_NAMES)
    if name == "downshift-fmi3-mixed":
        return downshift_structure(fmu_dir, name=name, fmi3=MIXED_FMI3)
    if name == "downshift-standalone":
        return downshift_structure(standalone_dir(fmu_dir), name=name)
    raise KeyError(f"unknown system '{name}'; the systems are {', '.join(NAMES)}")


def write_systems(systems_dir: Path = SYSTEMS_DIR, fmu_dir: Path = CHECKOUT_FMU_DIR) -> list[Path]:
    """Write every system's SystemStructure.ssd (FMU sources relative to each file)."""
    return [structure(name, fmu_dir).write_ssd(Path(systems_dir) / name) for name in NAMES]
