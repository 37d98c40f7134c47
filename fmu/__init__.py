"""FMI 2.0 Co-Simulation (and Model Exchange) export of the component library (pythonfmu).

Packed into every component FMU: ``component_slave.py`` (the runtime slave: a block or
system as a pythonfmu slave) with ``variables.py`` (its variable table: kind, slot, unit,
range of each Real, the FMI parameter names), ``own_code.py`` (the check that the FMU runs the
packages it carries), ``value_cache.py`` (the value cache shared with the C front ends),
``model_description.py`` (the modelDescription.xml it writes) and ``tolerance.py`` (the
integrator's tolerance); ``hydraulic_unit.py``, ``gearset.py``, ``shift_controller.py``,
``motor.py`` and ``vehicle.py`` are the thin scripts pythonfmu builds
into the component FMUs. ``model_exchange.py`` (a slave that is also a Model Exchange FMU) with
``me_front_end.py`` (the function through which the C front end calls it) make the Model
Exchange FMUs, from scripts ``build.py`` writes. Build side (not packed into the FMUs): ``components.py``
is the table of the component FMUs (name, script, interfaces), ``build.py`` builds them and
the vendor C FMUs of ``vendor/`` (``cfmu.py``), ``shim.py`` packs the C front end
(``shim/``), ``filelock.py`` serializes builds. ``build_fmu.py`` at the repository root
builds them all.
"""
