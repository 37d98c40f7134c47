"""Systems: blocks and sub-systems composed by named connections, and their flattening.

A :class:`System` holds blocks (or other systems) and connections
``("src.output", "dst.input")``; it may expose inputs and outputs of its
children under names of its own, so it can be used inside another system
like a block. Local checks run when the system is created (unknown block or
port, an input driven twice, incompatible units); the checks that need the
whole tree run when it is flattened (an unconnected input without a default,
algebraic loops).

:func:`flatten` turns a system into a :class:`FlatSystem`: the leaf blocks with
their states laid out in one vector and a fixed evaluation schedule of the
outputs that honours direct feedthrough. The monolithic solver
(:mod:`blocks.simulate`) and hosts that wrap a whole system (an FMU) step a
FlatSystem.
"""
from __future__ import annotations

import operator
from dataclasses import dataclass, field
from typing import Any, Iterable, Mapping, Sequence

from .core import Block, BlockError, SampledBlock
from .units import Unit


class CompositionError(BlockError):
    """A bad connection or composition, with a message naming both ends."""


def _split(ref: str, where: str) -> tuple[str, str]:
    child, dot, port = str(ref).partition(".")
    if not dot or not child or not port or "." in port:
        raise CompositionError(f"{where}: '{ref}' is not of the form 'block.port'")
    return child, port


@dataclass(frozen=True)
class _PortInfo:
    unit: Unit
    description: str
    default: float | None = None


class System:
    """A composition of blocks and sub-systems.

    Parameters
    ----------
    name: the system's name (used as a path prefix in results).
    blocks: the children (Block or System instances) with unique names.
    connections: ``("src.output", "dst.input")`` pairs, output to input.
    inputs: ``{exposed_name: "child.input" or [..]}``: inputs of the system,
        each feeding one or more child inputs.
    outputs: ``{exposed_name: "child.output"}``: outputs of the system.
    """

    def __init__(self, name: str, blocks: Iterable[Block | "System"],
                 connections: Iterable[tuple[str, str]] = (),
                 inputs: Mapping[str, str | Sequence[str]] | None = None,
                 outputs: Mapping[str, str] | None = None):
        self.name = str(name)
        self.children: dict[str, Block | System] = {}
        for child in blocks:
            if not isinstance(child, (Block, System)):
                raise CompositionError(f"system '{self.name}': {child!r} is neither a Block nor a System")
            if child.name in self.children:
                raise CompositionError(f"system '{self.name}': two children are named '{child.name}'")
            self.children[child.name] = child
        self.connections: list[tuple[str, str]] = []
        self.exposed_inputs: dict[str, list[tuple[str, str]]] = {}
        self.exposed_outputs: dict[str, tuple[str, str]] = {}
        driven: dict[tuple[str, str], str] = {}

        def drive(dst: tuple[str, str], by: str):
            if dst in driven:
                raise CompositionError(f"system '{self.name}': input '{dst[0]}.{dst[1]}' is driven twice: "
                                   f"by {driven[dst]} and by {by}")
            driven[dst] = by

        for name_, targets in (inputs or {}).items():
            self._check_exposed_name(name_)
            refs = [targets] if isinstance(targets, str) else list(targets)
            resolved = []
            for ref in refs:
                dst = _split(ref, f"system '{self.name}': exposed input '{name_}'")
                self._port(dst, "input", f"exposed input '{name_}'")
                drive(dst, f"the system input '{self.name}.{name_}'")
                resolved.append(dst)
            units = {self._port(d, 'input', '').unit.exponents for d in resolved}
            if len(units) > 1:
                raise CompositionError(f"system '{self.name}': exposed input '{name_}' feeds inputs of different "
                                   f"units: {', '.join(f'{c}.{p}' for c, p in resolved)}")
            self.exposed_inputs[name_] = resolved
        for name_, ref in (outputs or {}).items():
            self._check_exposed_name(name_)
            if name_ in self.exposed_inputs:
                raise CompositionError(f"system '{self.name}': '{name_}' is exposed both as input and output")
            src = _split(ref, f"system '{self.name}': exposed output '{name_}'")
            self._port(src, "output", f"exposed output '{name_}'")
            self.exposed_outputs[name_] = src
        for pair in connections:
            try:
                src_ref, dst_ref = pair
            except (TypeError, ValueError):
                raise CompositionError(f"system '{self.name}': connection {pair!r} is not a "
                                       "(source, destination) pair") from None
            where = f"system '{self.name}': connection {src_ref} -> {dst_ref}"
            src = _split(src_ref, where)
            dst = _split(dst_ref, where)
            s = self._port(src, "output", where)
            d = self._port(dst, "input", where)
            if not s.unit.compatible(d.unit):
                raise CompositionError(f"{where}: incompatible units '{s.unit.name}' (output {src_ref}) and "
                                   f"'{d.unit.name}' (input {dst_ref})")
            drive(dst, f"'{src_ref}'")
            self.connections.append((f"{src[0]}.{src[1]}", f"{dst[0]}.{dst[1]}"))

    def _check_exposed_name(self, name_: str) -> None:
        if not str(name_).isidentifier():
            raise CompositionError(f"system '{self.name}': exposed port name {name_!r} is not an identifier")
        if name_ in self.children:
            raise CompositionError(f"system '{self.name}': exposed port '{name_}' has the name of a child")

    def _port(self, ref: tuple[str, str], kind: str, where: str) -> _PortInfo:
        """Describe port ``ref`` of a child; raise naming it when it is unknown or of the wrong kind."""
        child_name, port = ref
        child = self.children.get(child_name)
        if child is None:
            raise CompositionError(f"system '{self.name}': {where}: unknown block '{child_name}' "
                               f"(children: {', '.join(self.children) or 'none'})")
        info = child.port_info(port, kind)
        if info is None:
            other = "output" if kind == "input" else "input"
            hint = (f"; '{port}' is an {other}, not an {kind}" if child.port_info(port, other) is not None
                    else f"; its {kind}s: {', '.join(child.port_names(kind)) or 'none'}")
            raise CompositionError(f"system '{self.name}': {where}: '{child_name}' has no {kind} '{port}'{hint}")
        return info

    # the block-like port interface, used by a parent system
    def port_names(self, kind: str) -> list[str]:
        return list(self.exposed_inputs if kind == "input" else self.exposed_outputs)

    def port_info(self, port: str, kind: str) -> _PortInfo | None:
        if kind == "input":
            targets = self.exposed_inputs.get(port)
            if not targets:
                return None
            infos = [self._port(t, "input", "") for t in targets]
            defaults = {i.default for i in infos}
            return _PortInfo(infos[0].unit, infos[0].description,
                             infos[0].default if len(defaults) == 1 else None)
        src = self.exposed_outputs.get(port)
        return None if src is None else self._port(src, "output", "")

    def __repr__(self):
        return f"System({self.name!r}, {list(self.children)})"


def _block_port_names(self: Block, kind: str) -> list[str]:
    return list(self.input_specs if kind == "input" else self.output_specs)


def _block_port_info(self: Block, port: str, kind: str) -> _PortInfo | None:
    spec = (self.input_specs if kind == "input" else self.output_specs).get(port)
    if spec is None:
        return None
    return _PortInfo(spec.unit, spec.description, getattr(spec, "default", None))


Block.port_names = _block_port_names
Block.port_info = _block_port_info


# ---------------------------------------------------------------------------- flattening
@dataclass
class Leaf:
    """A leaf block of a flattened system with its place in the state and signal vectors."""

    path: str
    block: Block
    state_slice: slice
    event_slice: slice
    input_slots: list[int] = field(default_factory=list)
    output_slots: list[int] = field(default_factory=list)
    #: signals -> tuple of this leaf's inputs (set by FlatSystem)
    get_inputs: Any = None


class FlatSystem:
    """A system flattened to leaf blocks, one state vector and one signal vector.

    ``signals`` holds one slot per leaf output, per constant (input defaults),
    per external input (unconnected top-level inputs a host sets with
    :meth:`set_external_inputs`) and per unit-converted input.
    """

    def __init__(self, root: System | Block, *, allow_external_inputs: bool = False):
        self.name = root.name
        self.leaves: list[Leaf] = []
        self.signal_names: list[str] = []
        self.signal_units: list[str] = []
        self._constants: dict[int, float] = {}
        self._slot_of_output: dict[tuple[int, str], int] = {}
        self.aliases: dict[str, str] = {}           # exposed path -> leaf port path
        self.external_inputs: dict[str, int] = {}   # top-level exposed input name -> slot
        self._conversions: list[tuple[int, int, float, float]] = []  # (dst, src, factor, offset)
        self._collect(root, allow_external_inputs)
        self.n_states = self.leaves[-1].state_slice.stop if self.leaves else 0
        self.n_events = self.leaves[-1].event_slice.stop if self.leaves else 0
        self.sampled = [lf for lf in self.leaves if isinstance(lf.block, SampledBlock)]
        #: the blocks that can ask to end a run (they override Block.finished)
        self._finishers = [lf.block for lf in self.leaves if type(lf.block).finished is not Block.finished]
        self._schedule = self._make_schedule()
        self.signals: list[float] = [0.0] * len(self.signal_names)
        for slot, value in self._constants.items():
            self.signals[slot] = value
        for lf in self.leaves:
            slots = lf.input_slots
            lf.get_inputs = (operator.itemgetter(*slots) if len(slots) > 1
                             else (lambda s, i=slots[0]: (s[i],)) if slots else (lambda s: ()))

    # -------------------------------------------------------------- construction
    def _collect(self, root, allow_external):
        """Walk the tree, create leaves, signal slots and resolve every leaf input."""
        state_pos = event_pos = 0

        def walk(node, path):
            nonlocal state_pos, event_pos
            if isinstance(node, Block):
                n_x = len(node.state_specs)
                n_e = len(node.events)
                leaf = Leaf(path, node, slice(state_pos, state_pos + n_x),
                            slice(event_pos, event_pos + n_e))
                state_pos += n_x
                event_pos += n_e
                idx = len(self.leaves)
                self.leaves.append(leaf)
                for oname, spec in node.output_specs.items():
                    slot = self._new_slot(f"{path}.{oname}", spec.unit.name)
                    self._slot_of_output[(idx, oname)] = slot
                    leaf.output_slots.append(slot)
                return {"leaf": idx}
            info = {"children": {}}
            for cname, child in node.children.items():
                info["children"][cname] = walk(child, f"{path}.{cname}" if path else cname)
            return info

        tree = walk(root, root.name)

        def leaf_output(node, info, port, path):
            """The leaf (index, output name) behind output ``port`` of ``node``."""
            if isinstance(node, Block):
                return info["leaf"], port
            c, p = node.exposed_outputs[port]
            return leaf_output(node.children[c], info["children"][c], p, f"{path}.{c}")

        def leaf_inputs(node, info, port):
            """All leaf (index, input name) fed by input ``port`` of ``node``."""
            if isinstance(node, Block):
                return [(info["leaf"], port)]
            out = []
            for c, p in node.exposed_inputs[port]:
                out += leaf_inputs(node.children[c], info["children"][c], p)
            return out

        sources: dict[tuple[int, str], tuple[str, Any]] = {}

        def resolve(node, info, path):
            if isinstance(node, Block):
                return
            for cname, child in node.children.items():
                resolve(child, info["children"][cname], f"{path}.{cname}")
            for src_ref, dst_ref in node.connections:
                sc, sp = src_ref.split(".")
                dc, dp = dst_ref.split(".")
                src_leaf = leaf_output(node.children[sc], info["children"][sc], sp, f"{path}.{sc}")
                for dst in leaf_inputs(node.children[dc], info["children"][dc], dp):
                    sources[dst] = ("output", src_leaf, f"{path}.{src_ref}", f"{path}.{dst_ref}")
            for oname, (c, p) in node.exposed_outputs.items():
                li, lp = leaf_output(node.children[c], info["children"][c], p, "")
                self.aliases[f"{path}.{oname}"] = self.signal_names[self._slot_of_output[(li, lp)]]

        resolve(root, tree, root.name)
        if isinstance(root, System):
            for ename in root.exposed_inputs:
                targets = leaf_inputs(root, tree, ename)
                info = root.port_info(ename, "input")
                if allow_external:
                    slot = self._new_slot(f"{root.name}.{ename}", info.unit.name)
                    self.external_inputs[ename] = slot
                    self._constants[slot] = 0.0 if info.default is None else float(info.default)
                    for dst in targets:
                        sources[dst] = ("external", slot, f"{root.name}.{ename}", None)
        elif allow_external:
            idx = tree["leaf"]
            for iname, spec in root.input_specs.items():
                slot = self._new_slot(f"{root.name}.{iname}", spec.unit.name)
                self.external_inputs[iname] = slot
                self._constants[slot] = 0.0 if spec.default is None else float(spec.default)
                sources[(idx, iname)] = ("external", slot, f"{root.name}.{iname}", None)

        for idx, leaf in enumerate(self.leaves):
            for iname, spec in leaf.block.input_specs.items():
                src = sources.get((idx, iname))
                if src is None:
                    if spec.default is None:
                        raise CompositionError(f"input '{leaf.path}.{iname}' is not connected and has no default "
                                           f"(unit {spec.unit.name}: {spec.description or 'no description'})")
                    slot = self._new_slot(f"{leaf.path}.{iname}", spec.unit.name)
                    self._constants[slot] = float(spec.default)
                elif src[0] == "external":
                    slot = src[1]
                else:
                    src_slot = self._slot_of_output[src[1]]
                    src_unit = self.leaves[src[1][0]].block.output_specs[src[1][1]].unit
                    if src_unit.name == spec.unit.name or (src_unit.factor == spec.unit.factor
                                                           and src_unit.offset == spec.unit.offset):
                        slot = src_slot
                    else:
                        factor, offset = src_unit.conversion_to(spec.unit)
                        slot = self._new_slot(f"{leaf.path}.{iname}", spec.unit.name)
                        self._conversions.append((slot, src_slot, factor, offset))
                leaf.input_slots.append(slot)

    def _new_slot(self, name: str, unit: str) -> int:
        self.signal_names.append(name)
        self.signal_units.append(unit)
        return len(self.signal_names) - 1

    def _make_schedule(self):
        """Order the output evaluations so every output is computed after the
        outputs its direct-feedthrough inputs come from; detect algebraic loops."""
        producer: dict[int, tuple[int, str]] = {s: k for k, s in self._slot_of_output.items()}
        converted = {dst: src for dst, src, _, _ in self._conversions}

        def source_output(slot):
            slot = converted.get(slot, slot)
            return producer.get(slot)

        deps: dict[tuple[int, str], list[tuple[int, str]]] = {}
        for idx, leaf in enumerate(self.leaves):
            in_names = list(leaf.block.input_specs)
            for oname, spec in leaf.block.output_specs.items():
                needed = []
                for iname in spec.depends_on:
                    src = source_output(leaf.input_slots[in_names.index(iname)])
                    if src is not None:
                        needed.append(src)
                deps[(idx, oname)] = needed
        order = _kahn(deps)
        if order is None:
            self._report_loop(deps)
        # one outputs() call per block when the block-level graph allows it
        with_outputs = [i for i, lf in enumerate(self.leaves) if lf.block.output_specs]
        block_deps = {i: {d[0] for (bi, _), ds in deps.items() if bi == i for d in ds} for i in with_outputs}
        block_order = _kahn(block_deps)
        if block_order is not None:
            groups = [(i, list(range(len(self.leaves[i].block.output_specs)))) for i in block_order]
        else:
            groups = []
            for idx, oname in order:
                j = list(self.leaves[idx].block.output_specs).index(oname)
                if groups and groups[-1][0] == idx:
                    groups[-1][1].append(j)
                else:
                    groups.append((idx, [j]))
        conv_after: dict[int, list] = {}
        for dst, src, f, o in self._conversions:
            conv_after.setdefault(src, []).append((dst, src, f, o))
        # per group: (leaf, its state slice, its outputs' (index, slot) pairs, the span (first,
        # end, count) of slots when they are all the block's outputs on consecutive slots (stored
        # by one slice assignment), the unit conversions fed by the stored slots (applied after
        # them: they write converted input slots, never an output slot)
        schedule = []
        for idx, js in groups:
            leaf = self.leaves[idx]
            stores = [(j, leaf.output_slots[j]) for j in js]
            first = stores[0][1]
            whole = js == list(range(len(leaf.block.output_specs)))
            span = ((first, first + len(stores), len(stores))
                    if whole and all(slot == first + j for j, slot in stores) else None)
            convs = [c for _, slot in stores for c in conv_after.get(slot, ())]
            schedule.append((leaf, leaf.state_slice, stores, span, convs))
        return schedule

    def _report_loop(self, deps):
        """Find one cycle among the outputs Kahn's algorithm could not order; raise naming it."""
        done = _kahn_partial(deps)
        stuck = [n for n in deps if n not in done]
        stuck_set = set(stuck)
        path, seen = [stuck[0]], {stuck[0]: 0}
        while True:
            nxt = next(d for d in deps[path[-1]] if d in stuck_set)
            if nxt in seen:
                cycle = path[seen[nxt]:] + [nxt]
                break
            seen[nxt] = len(path)
            path.append(nxt)
        names = [f"{self.leaves[i].path}.{o}" for i, o in reversed(cycle)]
        blocks = sorted({self.leaves[i].path for i, _ in cycle})
        raise CompositionError("algebraic loop through direct-feedthrough outputs: " + " -> ".join(names)
                           + f" (blocks: {', '.join(blocks)})")

    # ------------------------------------------------------------- evaluation
    def initial_state(self) -> list[float]:
        x: list[float] = []
        for leaf in self.leaves:
            x0 = [float(v) for v in leaf.block.initial_state()]
            if len(x0) != len(leaf.block.state_specs):
                raise BlockError(f"block '{leaf.path}': initial_state() gave {len(x0)} values for "
                                 f"{len(leaf.block.state_specs)} states")
            x += x0
        return x

    def constant_slots(self) -> list[int]:
        """The signal slots that hold constants (the defaults of unconnected inputs)."""
        return list(self._constants)

    def set_external_inputs(self, values: Mapping[str, float]) -> None:
        for name, v in values.items():
            try:
                self.signals[self.external_inputs[name]] = float(v)
            except KeyError:
                raise CompositionError(f"system '{self.name}' has no external input '{name}'; "
                                   f"it has: {', '.join(self.external_inputs) or 'none'}") from None

    def evaluate(self, t: float, x: Sequence[float]) -> list[float]:
        """Compute every output at (t, x) into :attr:`signals` and return it (x: a list of floats)."""
        sig = self.signals
        for leaf, sl, stores, span, convs in self._schedule:
            y = leaf.block.outputs(t, x[sl], leaf.get_inputs(sig))
            if span is not None and len(y) == span[2]:
                sig[span[0]:span[1]] = y
            else:
                for j, slot in stores:
                    sig[slot] = y[j]
            for dst, src, f, o in convs:
                sig[dst] = f * sig[src] + o
        return sig

    def derivatives(self, t: float, x: Sequence[float]) -> list[float]:
        """dx/dt at (t, x); evaluates the outputs first."""
        sig = self.evaluate(t, x)
        dx: list[float] = []
        for leaf in self.leaves:
            if leaf.state_slice.stop > leaf.state_slice.start:
                dx.extend(leaf.block.derivatives(t, x[leaf.state_slice], leaf.get_inputs(sig)))
        return dx

    def event_indicators(self, t: float, x: Sequence[float]) -> list[float]:
        sig = self.evaluate(t, x)
        g: list[float] = []
        for leaf in self.leaves:
            if leaf.block.events:
                g.extend(leaf.block.event_indicators(t, x[leaf.state_slice], leaf.get_inputs(sig)))
        return g

    def event_name(self, index: int) -> tuple[Leaf, str]:
        for leaf in self.leaves:
            if leaf.event_slice.start <= index < leaf.event_slice.stop:
                return leaf, leaf.block.events[index - leaf.event_slice.start]
        raise IndexError(index)

    def handle_event(self, t: float, x: list[float], index: int) -> list[float]:
        """Let the block owning event ``index`` handle it; return the (possibly corrected) state."""
        leaf, name = self.event_name(index)
        sig = self.evaluate(t, x)
        new = leaf.block.on_event(t, x[leaf.state_slice], leaf.get_inputs(sig), name)
        if new is not None:
            x = list(x)
            x[leaf.state_slice] = [float(v) for v in new]
        return x

    def sample(self, t: float, x: Sequence[float], due: Iterable[Leaf]) -> None:
        """Run the sampled blocks ``due`` at t with the current outputs (in schedule order)."""
        for leaf in due:
            sig = self.evaluate(t, x)
            leaf.block.sample(t, leaf.get_inputs(sig))

    def finished(self, t: float) -> bool:
        """True when a block asks the run to end (Block.finished)."""
        for block in self._finishers:
            if block.finished(t):
                return True
        return False

    # ---------------------------------------------------------- state capture
    def get_memory(self) -> dict[str, Any]:
        return {leaf.path: leaf.block.get_memory() for leaf in self.leaves}

    def set_memory(self, memory: Mapping[str, Any]) -> None:
        for leaf in self.leaves:
            leaf.block.set_memory(memory[leaf.path])

    def external_dependencies(self, slot: int, *, through_samples: bool = True) -> set[str]:
        """Names of the external inputs that signal ``slot`` depends on directly
        (through direct-feedthrough outputs and unit conversions). With
        ``through_samples``, a sampled block's outputs count as depending on all
        its inputs: they do at its sample instants."""
        producer = {s: k for k, s in self._slot_of_output.items()}
        converted = {dst: src for dst, src, _, _ in self._conversions}
        external = {s: name for name, s in self.external_inputs.items()}
        found: set[str] = set()
        seen: set[int] = set()
        stack = [slot]
        while stack:
            s = stack.pop()
            if s in seen:
                continue
            seen.add(s)
            if s in external:
                found.add(external[s])
            elif s in converted:
                stack.append(converted[s])
            elif s in producer:
                idx, oname = producer[s]
                leaf = self.leaves[idx]
                names = list(leaf.block.input_specs)
                if through_samples and isinstance(leaf.block, SampledBlock):
                    needed = names
                else:
                    needed = leaf.block.output_specs[oname].depends_on
                stack.extend(leaf.input_slots[names.index(n)] for n in needed)
        return found

    # ------------------------------------------------------------- naming
    def state_names(self) -> list[str]:
        """Result column of each state: ``path.state.NAME`` (a state may share its name with an output)."""
        return [f"{leaf.path}.state.{s}" for leaf in self.leaves for s in leaf.block.state_specs]

    def state_units(self) -> list[str]:
        return [spec.unit.name for leaf in self.leaves for spec in leaf.block.state_specs.values()]

    def state_abs_tolerances(self, default: float) -> list[float]:
        return [default if spec.abs_tol is None else spec.abs_tol
                for leaf in self.leaves for spec in leaf.block.state_specs.values()]

    def input_columns(self) -> list[tuple[str, int]]:
        """(leaf input path, slot) of every leaf input (its value is the slot's)."""
        return [(f"{leaf.path}.{iname}", slot) for leaf in self.leaves
                for iname, slot in zip(leaf.block.input_specs, leaf.input_slots)]


def _kahn_partial(deps: Mapping) -> list:
    """Kahn's algorithm over ``deps`` (node -> nodes it needs, self-loops included):
    the nodes that can be ordered, in order. Needs outside ``deps`` are ignored."""
    needed_by: dict = {n: [] for n in deps}
    missing = {n: 0 for n in deps}
    for n, ds in deps.items():
        for d in set(ds):
            if d in needed_by:
                needed_by[d].append(n)
                missing[n] += 1
    ready = [n for n in deps if missing[n] == 0]
    order = []
    while ready:
        n = ready.pop(0)
        order.append(n)
        for m in needed_by[n]:
            missing[m] -= 1
            if missing[m] == 0:
                ready.append(m)
    return order


def _kahn(deps: Mapping) -> list | None:
    """A topological order of ``deps``, or None when it has a cycle."""
    order = _kahn_partial(deps)
    return order if len(order) == len(deps) else None


def flatten(root: System | Block, *, allow_external_inputs: bool = False) -> FlatSystem:
    """Flatten ``root`` for simulation; runs the whole-tree checks."""
    return FlatSystem(root, allow_external_inputs=allow_external_inputs)
