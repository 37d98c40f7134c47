"""Everything that talks to an FMU, of any FMI version and interface: the slaves (an FMI-version
binding driven by an interface strategy: Co-Simulation stepping, Model Exchange integration
with CVODE), the worker process of an isolated FMU, and the descriptions read from a
modelDescription.xml (FMI 2.0 and 3.0) with their units. docs/architecture.md lists the modules.
"""
