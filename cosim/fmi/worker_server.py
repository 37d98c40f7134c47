"""The worker process of an isolated FMU (``python -m cosim.fmi.worker_server FD``): the other end of
:class:`cosim.fmi.worker.WorkerSlave`.

It serves one FMU over the socket ``FD`` (:mod:`multiprocessing.connection` framing, pickled
messages ``(op, pending inputs, args)``, one reply ``(0, result)`` or ``(1, encoded error)`` per
message) until the socket closes or the FMU is freed. The slave it holds is the one the master's
process would hold for the FMU's version and interface (:func:`cosim.fmi.interface_choice.local_slave`):
an :class:`cosim.fmi.slave.FMUSlave` of the FMU's FMI version, Co-Simulation or Model Exchange
(integrated by its solver here, in the worker). Its inputs and outputs travel as one bytes
block each, in the kinds' order :data:`BLOCK_ORDER`. The process dies with its parent, the master or
its zygote (``PR_SET_PDEATHSIG`` on Linux), ignores SIGINT, SIGTERM and SIGHUP (sent to the whole process
group, they are the master's to handle: :data:`MASTER_SIGNALS`) and has Python's faulthandler
on, so a crash in the FMU's code names the call on stderr. It is started with ``-P`` (the
working directory is not on its ``sys.path``): only this package's code is imported. It is forked by
the master's zygote (:mod:`cosim.fmi.worker_zygote`, its parent then), or started as its own process.
"""
from __future__ import annotations

import logging
import pickle
import signal
import sys
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ..errors import CosimError, FMIStatusError
from .interface_choice import local_slave
from .slave import KINDS, Slave

__all__ = ["WorkerServer", "encode_error", "main", "die_with_parent", "BLOCK_ORDER", "MASTER_SIGNALS"]

#: Real, Integer, Boolean: the layout of the input and output blocks
BLOCK_ORDER = tuple(KINDS)


def encode_error(e: BaseException) -> dict:
    """An exception as the plain dict the master decodes (:meth:`cosim.fmi.worker.WorkerSlave`)."""
    d = {"type": type(e).__name__, "message": str(e)}
    if isinstance(e, CosimError):
        d.update(cosim=True, component=e.component, variable=e.variable, time=e.time)
        if isinstance(e, FMIStatusError):
            d.update(type="FMIStatusError", function=e.function, status=e.status, fmu_log=e.fmu_log)
    else:
        import traceback
        tb = traceback.extract_tb(e.__traceback__)
        if tb:
            d["message"] = f"{e} (at {Path(tb[-1].filename).name}:{tb[-1].lineno} in {tb[-1].name})"
    return d


class WorkerServer:
    """The slave of the worker process and its buffers; :meth:`handle` answers one call."""

    def __init__(self):
        self.slave: Slave | None = None
        self.ins: list[np.ndarray] = []
        self.outs: list[np.ndarray] = []
        self.states: dict[int, Any] = {}

    def apply(self, pending: bytes) -> None:
        """Set the inputs from the master's pending block."""
        off = 0
        for buf in self.ins:
            buf[:] = np.frombuffer(pending, dtype=buf.dtype, count=len(buf), offset=off)
            off += buf.nbytes
        self.slave.write_inputs()

    def outputs(self) -> bytes:
        self.slave.read_outputs()
        outs = self.outs
        if len(outs) == 1:
            return outs[0].tobytes()
        return b"".join(b.tobytes() for b in outs)

    def left_limits(self, t: float):
        """An ME slave's outputs before an event at the end of its step ending at ``t`` [s], else None."""
        return self.slave.left_limits(t)

    def handle(self, op: str, args):
        s = self.slave
        if op == "step":
            t, h = args
            if not s.do_step(t, h):
                last = s.last_successful_time
                return False, last, self.left_limits(last) if last is not None else None
            return True, self.outputs(), self.left_limits(t + h)
        if op == "sync":
            return self.outputs()
        if op == "load":
            name, path, desc = args
            self.slave = local_slave(name, path, desc)
            return self.slave.unzip_dir
        if op in _LIFECYCLE:
            return getattr(s, _LIFECYCLE[op])(*args)
        if op == "bind":
            return self.bind(*args)
        if op == "get_state":
            st = s.get_state()
            key = id(st)
            self.states[key] = st
            return key
        if op == "set_state":
            return s.set_state(self.states[args[0]])
        if op == "free_state":
            return s.free_state(self.states.pop(args[0], None))
        if op == "free":
            if s is not None:
                s.free()
            return None
        if op == "log":
            return s.recent_log() if s is not None else []
        raise ValueError(f"unknown worker call {op!r}")

    def bind(self, spec_in: dict, spec_out: dict) -> None:
        ins, outs = {}, {}
        self.ins, self.outs = [], []
        for spec, table, lst in ((spec_in, ins, self.ins), (spec_out, outs, self.outs)):
            for kind in BLOCK_ORDER:
                if kind in spec:
                    vrs = np.array(spec[kind], dtype=np.uint32)
                    buf = np.zeros(len(vrs), dtype=KINDS[kind])
                    table[kind] = (vrs, buf)
                    lst.append(buf)
        self.slave.bind(ins, outs)


#: the calls that go straight to the slave's method of that name
_LIFECYCLE = {"instantiate": "instantiate", "setup": "setup_experiment", "enter": "enter_initialization_mode",
              "exit": "exit_initialization_mode", "set": "set_values", "get": "get_values",
              "terminate": "terminate", "record": "record", "max_step": "set_max_step",
              "me_limits": "set_me_limits"}


#: the signals a worker ignores: sent to the whole process group (Ctrl-C, ``timeout``, a terminal
#: hanging up, systemd stopping a unit), they are the master's to handle; it stops the run as
#: ``interrupted`` and then stops its workers (which also die with it, through their zygote)
MASTER_SIGNALS = tuple(getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, n))


def die_with_parent() -> None:
    """Be killed (SIGKILL) when the parent thread ends (Linux: ``PR_SET_PDEATHSIG``; elsewhere nothing)."""
    if sys.platform.startswith("linux"):
        try:
            import ctypes
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, signal.SIGKILL)          # PR_SET_PDEATHSIG
        except Exception:
            pass


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m cosim.fmi.worker_server FD``: serve one FMU over the socket ``FD`` until it closes."""
    import faulthandler
    from multiprocessing.connection import Connection

    argv = list(sys.argv[1:] if argv is None else argv)
    faulthandler.enable()
    die_with_parent()
    for sig in MASTER_SIGNALS:       # Ctrl-C, a kill of the process group (timeout, systemd): the master's
        signal.signal(sig, signal.SIG_IGN)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    conn = Connection(int(argv[0]))
    w = WorkerServer()
    op = None
    while True:
        try:
            msg = conn.recv_bytes()
        except (EOFError, OSError):
            break
        op, pending, args = pickle.loads(msg)
        try:
            if pending is not None:
                w.apply(pending)
            reply = (0, w.handle(op, args))
        except BaseException as e:        # noqa: BLE001 - everything goes back to the master
            reply = (1, encode_error(e))
        try:
            conn.send_bytes(pickle.dumps(reply, protocol=pickle.HIGHEST_PROTOCOL))
        except (EOFError, OSError):
            break
        if op == "free":
            break
    if w.slave is not None and op != "free":
        try:
            w.slave.free()
        except Exception:
            pass
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
