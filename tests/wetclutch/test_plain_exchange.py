"""The downshift under plain exchange (``feedthrough="none"``: every consumer gets the outputs of
the last step, as libcosim, OMSimulator and Ecos exchange) against the monolithic reference, in
our master and in libcosim (issue 25 item 2; docs/model-notes.md, "The driveline split under
plain exchange"). Targets: friction work within 1 % at 1e-3 s and 0.5 % at 1e-4 s."""
import numpy as np
import pytest

from cfmu_build import libcosim_run

from blocks import nominal_parameters
from wetclutch import cosimulation, kpis, signals, systems

pytestmark = pytest.mark.slow   # whole downshifts (our master, libcosim, the monolithic reference)

#: the controller is due every 1 ms; the run must pass the brake lock (about 0.59 s) for the KPIs
LIBCOSIM_END = 0.7
#: issue 25 item 2: the largest relative friction-work error against the monolithic run, per step [s]
TARGET = {1e-3: 0.01, 1e-4: 0.005}


def _fmu_dir(built_fmus):
    return next(iter(built_fmus.values())).parent


@pytest.fixture(scope="module")
def plain(built_fmus):
    """{step [s]: CosimRun} of the default downshift system with plain exchange."""
    return {h: cosimulation.run_downshift_cosim(step_size=h, feedthrough="none", fmu_dir=_fmu_dir(built_fmus))
            for h in (1e-3, 1e-4)}


def _relative(value, reference):
    return value / reference - 1.0


def test_plain_exchange_at_1ms_within_1_percent_friction_work(plain, downshift_reference):
    run = plain[1e-3]
    assert run.kpis["shift_completed"]
    err = _relative(run.kpis["friction_work_J"], downshift_reference.kpis["friction_work_J"])
    assert abs(err) < TARGET[1e-3], f"friction work {err:+.2%} against the monolithic reference"


def test_plain_exchange_sees_no_false_slip_in_locked_second_gear(plain, downshift_reference):
    """The controller leaves the pre-fill (a0) on its pressure rule, as the reference does, and
    never earlier: motor and output speed both come from the Gearset, so in locked 2nd gear they
    are equal in any exchange. (Taken from Gearset and Vehicle, they differed at 1 ms by one
    step's vehicle acceleration, 3.5e-3 rad/s, above the 1e-3 rad/s slip threshold: phase (a)
    began at 1-2 ms instead of 5 ms and the friction work was 26 % low.)"""
    for h, run in plain.items():
        assert run.kpis["phase_start_s"]["a"] >= downshift_reference.kpis["phase_start_s"]["a"] - 1e-9, h


def test_plain_exchange_at_0_1ms_within_half_a_percent(plain, downshift_reference):
    """The 0.5 % target at 1e-4 s (+0.08 % measured; +0.66 % while the HydraulicUnit published
    its pack forces as step means: docs/accuracy.md, "Pack forces at the point")."""
    err = _relative(plain[1e-4].kpis["friction_work_J"], downshift_reference.kpis["friction_work_J"])
    assert abs(err) < TARGET[1e-4], f"friction work {err:+.2%}"


def _libcosim_kpis(built_fmus, tmp_path, step):
    """The downshift system file run by libcosim (plain exchange by design) up to LIBCOSIM_END,
    its samples held on the base grid (the controller's come every 1 ms), and its KPIs."""
    structure = systems.downshift_structure(_fmu_dir(built_fmus))
    structure.write_ssd(tmp_path)
    names = cosimulation.record_list(structure, signals.cosim_columns("downshift"))
    samples, _, _ = libcosim_run(tmp_path, step, int(round(LIBCOSIM_END / step)), names)
    time = np.asarray(samples["Gearset.clutch_work"][0])
    assert time[-1] == pytest.approx(LIBCOSIM_END)      # libcosim ran past the lock (its end state is item 1's)
    raw = {"time": time}
    for name, (t, v) in samples.items():
        held = np.searchsorted(np.asarray(t), time + 1e-12, side="right") - 1
        raw[name] = np.asarray(v)[held]
    return kpis.downshift_kpis(kpis.from_prefixed(raw, signals.cosim_columns("downshift")),
                               free_travel=nominal_parameters()["free_travel"])


@pytest.mark.parametrize("step", [1e-3, 1e-4])
def test_libcosim_plain_exchange_within_the_target_and_equal_to_ours(built_fmus, downshift_reference, tmp_path, step):
    """libcosim on the same system file: within the target of the step (1 % of the monolithic
    friction work at 1e-3 s, 0.5 % at 1e-4 s) and equal to our master's run."""
    pytest.importorskip("libcosimpy")
    theirs = _libcosim_kpis(built_fmus, tmp_path, step)
    err = _relative(theirs["friction_work_J"], downshift_reference.kpis["friction_work_J"])
    assert abs(err) < TARGET[step], f"libcosim friction work {err:+.2%} against the monolithic reference"
    # our master started as libcosim starts (its propagation passes leave the Gearset-Vehicle loop
    # unconverged at t = 0) gives the same run
    ours = cosimulation.run_downshift_cosim(step_size=step, feedthrough="none", fmu_dir=_fmu_dir(built_fmus),
                                            initialization="libcosim").kpis
    for key in ("friction_work_J", "clutch_friction_work_J", "brake_friction_work_J", "shift_duration_s"):
        assert theirs[key] == pytest.approx(ours[key], rel=1e-9), key
