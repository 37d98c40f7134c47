"""Standalone FMUs: the components as C FMUs that need nothing but a C runtime (issue 26): the
generator of their C (:mod:`fmu.standalone.generate`), the runtime (``runtime/``), the contract with
the FMI shells (``include/wc_component.h``) and the cross-compiling toolchain
(:mod:`fmu.standalone.toolchain`)."""
