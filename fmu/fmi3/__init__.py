"""FMI 3.0 Co-Simulation export of the components (pythonfmu3).

Packed into every FMI 3.0 FMU: ``slave.py`` (:class:`~fmu.fmi3.slave.ComponentFmi3`, the FMI 3.0
slave that forwards every call to the component's FMI 2.0 slave of :mod:`fmu.component_slave`, so
both FMUs compute the same), ``model_description.py`` (its FMI 3.0 modelDescription.xml, from the
FMI 2.0 variable table of :mod:`fmu.variables`) and ``front_end.py`` (what the slave asks the C
front end). Build side (not packed): ``build.py`` (:func:`~fmu.fmi3.build.build_fmi3`,
:func:`~fmu.fmi3.build.ensure_built_fmi3`), ``pack.py`` (compiles ``front/fmi3_front.c``, the
FMI 3.0 C front end, and packs it into a built FMU).
"""
