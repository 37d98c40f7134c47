"""The value cache shared with the FMU's C front end (``fmu/shim/value_cache.h``): memory the
front end owns, one double per input and output, from which it serves fmi2SetReal/fmi3SetFloat64
of inputs and fmi2GetReal/fmi3GetFloat64 of up-to-date values without calling Python.

The model's side: :meth:`FrontEndCache.pull` at the start of each entry point takes the inputs
the front end stored since (they are newer than the model's); :meth:`FrontEndCache.push` at its
end writes back the inputs and, when they are up to date, the outputs, which makes the cache
valid again. Without a front end (pythonfmu's own library, a host that copied the library
elsewhere, an older front end, ``$FMU_VALUE_CACHE=0``) :data:`NO_CACHE` stands in and every call
reaches the model.

The values are signal values in the units of the FMU's variables; the caller gives the signal
list (``flat.signals``) and the list of its outputs, indexed by signal slot.

The front end is the FMU's library in its platform folder: :data:`FMI2_PLATFORM_DIR` for the FMI
2.0 FMUs (``fmu/shim/fmi2_front.c``), ``binaries/x86_64-linux`` for the FMI 3.0 ones
(``fmu/fmi3/front/fmi3_front.c``, :data:`fmu.fmi3.front_end.PLATFORM_DIR`); both share the C side
of the cache (``fmu/shim/value_cache.h``).
"""
from __future__ import annotations

import _ctypes
import ctypes
import operator
import os
import struct
from pathlib import Path
from collections.abc import Iterable, Mapping, Sequence

#: the FMI 2.0 platform folder of an FMU's binaries (Linux, 64 bit)
FMI2_PLATFORM_DIR = "binaries/linux64"


def values_getter(slots: Sequence[int]):
    """``f(list) -> tuple`` of the items at ``slots`` (an empty tuple for none)."""
    if not slots:
        return lambda values: ()
    if len(slots) == 1:
        return lambda values, i=slots[0]: (values[i],)
    return operator.itemgetter(*slots)


class NoCache:
    """No front-end cache: :meth:`pull` takes nothing, :meth:`push` writes nothing."""

    @staticmethod
    def pull(signals: list) -> bool:
        return False

    @staticmethod
    def push(signals: list, outputs: list | None) -> None:
        pass


#: the stand-in when the FMU's front end has no cache for the slave (it holds no state)
NO_CACHE = NoCache()


class FrontEndCache:
    """The attached cache. Layout: ``struct Shared`` of the C source, four int32 (abi, pending,
    pushed, outputs_fresh), then the doubles, the inputs' first; the flags are read and written
    through a memoryview, the doubles with precompiled :class:`struct.Struct` s (one C call for
    all of them; no numpy, no ctypes call)."""

    ABI = 1
    _PENDING, _PUSHED, _FRESH = 1, 2, 3   # int32 fields after abi
    _HEADER_BYTES = 16

    def __init__(self, address: int, input_slots: Sequence[int], output_slots: Sequence[int]):
        """Over the shared memory at ``address`` that holds the inputs at ``input_slots`` of the
        signal list, then the outputs at ``output_slots`` of the outputs' list."""
        n = len(input_slots) + len(output_slots)
        self._flags = memoryview((ctypes.c_int32 * 4).from_address(address)).cast("B").cast("i")
        self._values = memoryview((ctypes.c_double * n).from_address(address + self._HEADER_BYTES)).cast("B")
        self._input_slots = list(input_slots)
        self._input_values = values_getter(self._input_slots)
        self._output_values = values_getter(list(output_slots))
        self._inputs_struct = struct.Struct(f"={len(input_slots)}d")
        self._all_struct = struct.Struct(f"={n}d")

    @classmethod
    def attach(cls, resources: str | None, model_identifier: str, inputs: Sequence[tuple[int, int]],
               outputs: Sequence[tuple[int, int]],
               dependencies: Mapping[int, Iterable[int]],
               platform_dir: str = FMI2_PLATFORM_DIR) -> FrontEndCache | NoCache:
        """Attach to the front end constructing the slave (inside its instantiation or reset:
        fmi2Instantiate, fmi2Reset, fmi3InstantiateCoSimulation, fmi3Reset), or :data:`NO_CACHE`
        when there is none. ``inputs``, ``outputs``: [(value reference, signal slot)];
        ``dependencies``: {output value reference: the input value references it depends on
        directly} (the ModelStructure's).

        The front end is the host's loaded ``<resources>/../<platform_dir>/<model_identifier>.so``,
        opened with RTLD_NOLOAD (a copy that is not loaded is never loaded a second time) and
        closed again at once: the host's dlclose must still unload it, as without the cache."""
        if not resources or not hasattr(os, "RTLD_NOLOAD"):
            return NO_CACHE
        path = Path(resources).parent / platform_dir / f"{model_identifier}.so"
        try:
            library = ctypes.CDLL(str(path), mode=os.RTLD_NOLOAD | os.RTLD_NOW)
        except OSError:            # not loaded from there: pythonfmu's own library, or a copy elsewhere
            return NO_CACHE
        try:
            return cls._call_attach(library, inputs, outputs, dependencies) or NO_CACHE
        except Exception:
            # the cache only saves time: it must never fail the instantiation. A front end that
            # attached a cache the model then does not use is never pushed to, so it stays
            # invalid and passes every call on.
            return NO_CACHE
        finally:
            _ctypes.dlclose(library._handle)

    @classmethod
    def _call_attach(cls, library, inputs, outputs, dependencies) -> FrontEndCache | None:
        try:
            attach = library.fmuFrontEndCacheAttach
        except AttributeError:     # a front end from before the cache
            return None
        attach.restype = ctypes.c_void_p
        attach.argtypes = [ctypes.c_int32, ctypes.c_size_t, ctypes.POINTER(ctypes.c_uint32),
                           ctypes.POINTER(ctypes.c_int32), ctypes.c_size_t, ctypes.POINTER(ctypes.c_int32)]
        order = [*inputs, *outputs]
        # [(output index, input index)] into order: the pairs the front end marks stale by
        index = {vr: i for i, (vr, _) in enumerate(inputs)}
        deps = [(len(inputs) + j, index[dep]) for j, (vr, _) in enumerate(outputs)
                for dep in sorted(dependencies[vr])]
        vrs = (ctypes.c_uint32 * len(order))(*(vr for vr, _ in order))
        is_input = (ctypes.c_int32 * len(order))(*([1] * len(inputs) + [0] * len(outputs)))
        flat_deps = (ctypes.c_int32 * (2 * len(deps)))(*(i for pair in deps for i in pair))
        address = attach(cls.ABI, len(order), vrs, is_input, len(deps), flat_deps)
        if not address:   # not made by this front end, switched off or refused: fmuFrontEndCacheInfo says why
            return None
        return cls(address, [slot for _, slot in inputs], [slot for _, slot in outputs])

    def pull(self, signals: list) -> bool:
        """Take the inputs the front end stored since the last call; True when there were any."""
        if not self._flags[self._PENDING]:
            return False
        for slot, value in zip(self._input_slots, self._inputs_struct.unpack_from(self._values)):
            signals[slot] = value
        self._flags[self._PENDING] = 0
        return True

    def push(self, signals: list, outputs: list | None) -> None:
        """Write back the inputs and, unless None (not up to date), the outputs' signal list."""
        if outputs is None:
            self._inputs_struct.pack_into(self._values, 0, *self._input_values(signals))
        else:
            self._all_struct.pack_into(self._values, 0, *self._input_values(signals), *self._output_values(outputs))
        flags = self._flags
        flags[self._FRESH] = outputs is not None
        flags[self._PUSHED] = 1
