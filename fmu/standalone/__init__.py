"""Standalone (Python-free) C of the component FMUs: the generator (:mod:`fmu.standalone.generate`),
the runtime (``runtime/``) and the contract with the FMI shells (``include/wc_component.h``)."""
