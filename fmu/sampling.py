"""What a host needs to step a component FMU by itself: its DefaultExperiment and, for a component
with sampled blocks, the sample periods it declares (issue 24 items 3 and 4).

A sampled block (:class:`blocks.core.SampledBlock`, e.g. the 1 ms ShiftController) samples its
inputs at the multiples of its period, and the FMU refuses a communication step that crosses
such an instant (:meth:`blocks.stepper.Stepper.advance`). So:

* the **DefaultExperiment** of a sampled component steps at its (shortest) period, and stops
  after at most :data:`MAX_DEFAULT_STEPS` of them: FMPy, given no step, takes the stepSize as its
  output interval and doubles it until a run has at most 1000 (``fmpy.simulate_fmu``), which would
  cross sample instants over a longer run; a component without sampled blocks keeps the step and
  stop time of its class;
* the **sample periods** are declared in the modelDescription, so that a master checks a step
  before the run instead of failing at the first sample instant: FMI 2.0
  ``<VendorAnnotations><Tool name="wetclutch-cosim"><Sampling period="0.001"/></Tool>``, FMI 3.0
  ``<Annotations><Annotation type="wetclutch-cosim"><Sampling period="0.001"/></Annotation>``
  (read by :func:`cosim.fmi.fmu_description.sample_periods_of`; the contract: every communication
  step starts at a multiple of ``period`` [s] or between two, and does not cross the next one).
"""
from __future__ import annotations

from xml.etree.ElementTree import Element, SubElement

from pythonfmu import DefaultExperiment

#: the tool name of the vendor annotation
ANNOTATION_TOOL = "wetclutch-cosim"
#: the most steps of a sampled component's DefaultExperiment (FMPy's bound on output points)
MAX_DEFAULT_STEPS = 1000


def sample_periods(flat) -> tuple[float, ...]:
    """The distinct sample periods [s] of the sampled blocks of the flattened model ``flat``."""
    return tuple(sorted({float(leaf.block.sample_period) for leaf in flat.sampled}))


def default_experiment(flat, step: float, stop: float, rtol: float | None) -> DefaultExperiment:
    """The DefaultExperiment of a component: ``step`` and ``stop`` [s] of its class, or for a
    sampled one its shortest period and at most :data:`MAX_DEFAULT_STEPS` of them; the tolerance
    ``rtol`` [1] when it has continuous states."""
    periods = sample_periods(flat)
    if periods:
        step = periods[0]
        stop = min(stop, MAX_DEFAULT_STEPS * step)
    return DefaultExperiment(start_time=0.0, stop_time=stop, step_size=step,
                             tolerance=rtol if flat.n_states else None)


def _sampling(parent: Element, periods) -> None:
    for period in periods:
        SubElement(parent, "Sampling", period=repr(float(period)))


def annotate_fmi2(root: Element, periods) -> Element:
    """Add the FMI 2.0 vendor annotation of ``periods`` [s] to ``root`` (before ModelVariables)."""
    if periods:
        annotations = Element("VendorAnnotations")
        _sampling(SubElement(annotations, "Tool", name=ANNOTATION_TOOL), periods)
        root.insert(list(root).index(root.find("ModelVariables")), annotations)
    return root


def annotate_fmi3(root: Element, periods) -> Element:
    """Add the FMI 3.0 annotation of ``periods`` [s] to ``root`` (last, after ModelStructure)."""
    if periods:
        _sampling(SubElement(SubElement(root, "Annotations"), "Annotation", type=ANNOTATION_TOOL), periods)
    return root
