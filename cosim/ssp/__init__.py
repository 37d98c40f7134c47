"""System files and the system they describe: the SystemStructure model, SSP 1.0 read and write
(with the project's annotations and values), the checks of a system before a run (connectors,
connections, units, types, algebraic loops, accuracy warnings) and a lone FMU as a system.
docs/architecture.md lists the modules.
"""
