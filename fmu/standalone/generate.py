"""Generate the standalone C of a component FMU: ``python -m fmu.standalone.generate NAME OUTDIR``.

For a component of :data:`fmu.build.COMPONENTS` this builds the model exactly as its pythonfmu
slave does (the component class's ``build`` with the nominal set, flattened with external
inputs, its averaged outputs and its stepper kernel), traces the hot path of its
:class:`blocks.stepper.Stepper` into C (:mod:`blocks.codegen.flat`) and writes into OUTDIR

* ``<NAME>_model.c``: the model functions and the tables of ``wc_component.h`` (``WC_INFO``),
  then ``#include "wc_runtime.c"``: one translation unit, plain C99 and libm;
* the runtime (``fmu/standalone/runtime/``: ``wc_runtime.c``, ``wc_runtime.h``,
  ``wc_stepper.c``, ``wc_me.c``), ``rodas3.h`` (``blocks/native/``) and ``wc_component.h``
  (``fmu/standalone/include/``), copied.

Every table comes from the blocks and the parameter catalog: the FMI parameters are the
pythonfmu FMU's (:func:`fmu.variables.parameter_groups`, with the merged range of their
declarations and the nominal value), inputs and outputs those of ``ComponentSlave``, the states'
scales and tolerances the stepper's.
"""
from __future__ import annotations

import importlib
import math
import shutil
import sys
from pathlib import Path

from blocks import Block, flatten, nominal_parameters
from blocks.codegen.emit import c_literal, c_string
from blocks.codegen.flat import FlatTracer
from blocks.stepper import Stepper

from fmu.build import COMPONENTS
from fmu.variables import merged_range, output_spec, parameter_groups

__all__ = ["component_class", "generate", "RUNTIME_FILES"]

HERE = Path(__file__).resolve().parent
#: the files of the runtime every component's translation unit includes
RUNTIME_FILES = (HERE / "runtime" / "wc_runtime.c", HERE / "runtime" / "wc_runtime.h",
                 HERE / "runtime" / "wc_stepper.c", HERE / "runtime" / "wc_me.c",
                 HERE.parent.parent / "blocks" / "native" / "rodas3.h", HERE / "include" / "wc_component.h")


def component_class(name: str):
    """The pythonfmu slave class of component ``name`` (fmu/<module>.py)."""
    if name not in COMPONENTS:
        raise SystemExit(f"unknown component '{name}'; the components: {', '.join(COMPONENTS)}")
    module = importlib.import_module(f"fmu.{COMPONENTS[name][:-3]}")
    return getattr(module, name)


def _strings(values) -> str:
    return "{" + ", ".join(c_string(v) for v in values) + "}" if values else "{0}"


def _doubles(values) -> str:
    return "{" + ", ".join(c_literal(v) for v in values) + "}" if values else "{0}"


def _ints(values) -> str:
    return "{" + ", ".join(str(int(v)) for v in values) + "}" if values else "{0}"


def generate(name: str, outdir: str | Path) -> Path:
    """Write the C of component ``name`` into ``outdir`` (created); return the model file."""
    # the traced graphs of unrolled loops are deep (the emitter and the tracer recurse over them)
    sys.setrecursionlimit(max(sys.getrecursionlimit(), 20000))
    cls = component_class(name)
    model = cls.build(nominal_parameters())
    flat = flatten(model, allow_external_inputs=True)
    single = isinstance(model, Block)
    # outputs as ComponentSlave._register_ports
    out_names = list(model.output_specs) if single else list(model.exposed_outputs)
    out_slots, out_units = [], []
    for oname in out_names:
        path = f"{model.name}.{oname}"
        out_slots.append(flat.signal_names.index(flat.aliases.get(path, path)))
        spec = model.output_specs[oname] if single else output_spec(model, oname)
        out_units.append(spec.unit.name)
    averaged_slots = [out_slots[out_names.index(a)] for a in cls.averaged_outputs]
    stepper = Stepper(flat, averaged=averaged_slots, kernel=cls.kernel(flat, averaged_slots), native=False)
    # parameters as fmu.variables (the pythonfmu FMU's FMI parameters)
    groups = parameter_groups(flat, single_block=single)
    leaf_of = {id(lf.block): i for i, lf in enumerate(flat.leaves)}
    index = {}
    checks = []
    for gi, group in enumerate(groups.values()):
        for block, pname in group.targets:
            index[(leaf_of[id(block)], pname)] = gi
            spec = block.parameter_specs[pname]
            checks.append((gi, block.name, pname, spec.unit.name, spec.min, spec.max))
    tracer = FlatTracer(stepper, index, out_slots)
    tracer.trace_setup()
    tracer.layout_memory()
    tracer.trace_all()

    ranges = [merged_range(g.specs) for g in groups.values()]
    inputs = list(flat.external_inputs.items())
    input_units = [model.port_info(i, "input").unit.name for i, _ in inputs]
    sample_period = float(flat.sampled[0].block.sample_period) if flat.sampled else 0.0
    sizes = dict(WC_NP=len(groups), WC_NC=len(tracer.consts), WC_NU=len(inputs), WC_NY=len(out_names),
                 WC_NX=flat.n_states, WC_NAVG=len(averaged_slots), WC_NE=flat.n_events, WC_NM=tracer.n_memory,
                 WC_NSAMPLED=len(flat.sampled), WC_NCHECK=len(checks),
                 WC_ANALYTIC_JACOBIAN=int(stepper._analytic), WC_OWN_SOLVER=int(stepper._kernel_solver))
    lines = [f"/* {name}_model.c -- GENERATED by `python -m fmu.standalone.generate {name} OUTDIR` from the",
             " * block framework (blocks/codegen): do not edit; regenerate. Plain C99 + libm. */",
             *(f"#define {k} {v}" for k, v in sizes.items()),
             '#include "wc_runtime.h"', ""]
    lines.append("/* derived constants w->c[j]: " + "; ".join(
        f"{j}: {flat.leaves[li].path}.{'.'.join(map(str, path))}" for j, (li, path) in enumerate(tracer.consts))
        + " */")
    lines.append("/* memory w->m[k]: " + "; ".join(
        f"{s.start}: {flat.leaves[s.leaf].path}[{s.key!r}]" + (f" x{s.length}" if s.length else "")
        + (f" (strings {s.strings})" if s.strings else "") for s in tracer.mem) + " */")
    lines.append("static const wcm_check wcm_checks[WC_DIM(WC_NCHECK)] = {" + ", ".join(
        f"{{{g}, {c_string(b)}, {c_string(p)}, {c_string(u)}, {int(lo is not None)}, {int(hi is not None)}, "
        f"{c_literal(0.0 if lo is None else lo)}, {c_literal(0.0 if hi is None else hi)}}}"
        for g, b, p, u, lo, hi in checks) + "};")
    lines.append(f"static const int wcm_averaged_outputs[WC_DIM(WC_NAVG)] = "
                 f"{_ints([out_names.index(a) for a in cls.averaged_outputs])};")
    event_names = [f"{lf.path} {nm}" for lf, nm in (flat.event_name(k) for k in range(flat.n_events))]
    lines.append(f"static const char *const wcm_event_names[WC_DIM(WC_NE)] = {_strings(event_names)};")
    lines.append(f"static const char *const wcm_sampled_paths[WC_DIM(WC_NSAMPLED)] = "
                 f"{_strings([lf.path for lf in flat.sampled])};")
    lines.append(f"static const double wcm_atol[WC_DIM(WC_NX)] = {_doubles(stepper._atol)};")
    tables = {
        "parameter_names": _strings(list(groups)),
        "parameter_units": _strings([g.specs[0].unit.name for g in groups.values()]),
        "parameter_defaults": _doubles([g.value() for g in groups.values()]),
        "parameter_min": _doubles([-math.inf if r.min is None else r.min for r in ranges]),
        "parameter_max": _doubles([math.inf if r.max is None else r.max for r in ranges]),
        "parameter_tunable": _ints([all(s.tunable for s in g.specs) for g in groups.values()]),
        "input_names": _strings([i for i, _ in inputs]),
        "input_units": _strings(input_units),
        "input_starts": _doubles([flat.signals[s] for _, s in inputs]),
        "output_names": _strings(out_names),
        "output_units": _strings(out_units),
        "output_averaged": _ints([n in cls.averaged_outputs for n in out_names]),
        "state_names": _strings(flat.state_names()),
        "state_units": _strings(flat.state_units()),
        "state_nominals": _doubles(stepper._scale),
    }
    for key, value in tables.items():
        kind = ("const char *const" if "names" in key or "units" in key else
                "const int" if key in ("parameter_tunable", "output_averaged") else "const double")
        lines.append(f"static {kind} wcm_{key}[] = {value};")
    lines.append("")
    lines += tracer.outlined_functions()
    lines += tracer.functions
    lines.append(f"const wc_info WC_INFO = {{{c_string(name)}, WC_NP, WC_NU, WC_NY, WC_NX, WC_NE, "
                 + ", ".join(f"wcm_{k}" for k in tables) + f", {c_literal(sample_period)}, sizeof(wc_instance)}};")
    lines += ["", '#include "wc_runtime.c"', ""]
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    target = out / f"{name}_model.c"
    target.write_text("\n".join(lines))
    for f in RUNTIME_FILES:
        shutil.copyfile(f, out / f.name)
    return target


def main(argv=None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2:
        print("usage: python -m fmu.standalone.generate COMPONENT OUTDIR "
              f"(components: {', '.join(COMPONENTS)})", file=sys.stderr)
        return 2
    print(generate(args[0], args[1]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
