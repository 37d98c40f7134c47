"""FMI 2.0 Co-Simulation export of the component library (pythonfmu).

``adapter.py`` turns a block or system into a pythonfmu slave (with ``tolerance.py``, the
integrator's tolerance, and ``unit_definitions.py``); ``hydraulic_unit.py``, ``gearset.py``,
``shift_controller.py``, ``motor.py`` and ``vehicle.py`` are the thin scripts pythonfmu builds
into the component FMUs. Build side (not packed into the FMUs): ``build.py`` builds them and
the vendor C FMUs of ``vendor/`` (``cfmu.py``), ``shim.py`` packs the C front end
(``shim/``), ``filelock.py`` serializes builds. ``build_fmu.py`` at the repository root
builds them all.
"""
