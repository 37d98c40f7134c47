"""C from the block framework: the blocks' hot-path methods traced symbolically and written as C.

* :mod:`blocks.codegen.trace`: tracer values (an expression graph), both ways of every ``if``;
* :mod:`blocks.codegen.outline`: the component library's functions traced once each and called
  as one node (each a C function of its own);
* :mod:`blocks.codegen.emit`: the explored paths as nested ``if``/``else`` C in Python's
  floating-point operation order;
* :mod:`blocks.codegen.flat`: a flattened system and its stepper as the model functions of the
  standalone runtime (``fmu/standalone/runtime/wc_runtime.h``).

The component FMUs' generator on top of it is :mod:`fmu.standalone.generate`.
"""
