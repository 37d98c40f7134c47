"""Out-of-process FMUs: :class:`WorkerSlave` runs one FMU in its own worker process.

A crashing (segfault, abort, exit) or hanging FMU then ends the run with an error naming the
component, the FMI call and the simulation time, and the master process lives on to write its
results (the run's partial time series and ``run.json``).

Design:

* ``WorkerSlave(name, path, description, timeout=60.0)`` starts a worker, :mod:`cosim.fmi.worker_server`
  on the socket FD (forked by the master's zygote, :mod:`cosim.fmi.worker_zygote`, a clean process
  that imported the worker's modules once; never a fork of the master) and talks to it over a
  Unix socket pair with :mod:`multiprocessing.connection` framing and pickled messages. The worker
  holds the slave the master's process would hold (:func:`cosim.fmi.interface_choice.local_slave`) and
  answers one message per call.
* A Model Exchange component (``description.interface == "ModelExchange"``) gets an
  :class:`IsolatedMESlave`: its Model Exchange :class:`cosim.fmi.slave.FMUSlave`
  (:class:`cosim.fmi.me_integration.ModelExchangeIntegration`) and the CVODE solver run in the
  worker, and the master asks it what it asks an in-process one (``record()`` for ``run.json``,
  taken before the worker stops; ``left_limits(t)``, which comes back with each step's reply; the
  FMU state, which holds the solver's own). Results are bit-identical to the in-process slave.
* The hot path is one round trip per step: ``write_inputs`` copies the master's input buffers
  into a pending bytes block (no message), ``do_step`` sends it with the step and the worker sets
  the inputs, steps and returns the outputs, which ``read_outputs`` then copies into the master's
  buffers without a message. A ``read_outputs`` after new inputs (feedthrough refresh,
  initialization) costs one round trip.
* Every call waits at most ``timeout`` seconds (``startup_timeout`` for starting the worker and
  for fmi2Instantiate). A call that takes longer kills the worker (SIGKILL) and raises
  :class:`WorkerTimeoutError`; a worker that dies (the socket closes: segfault, abort, exit)
  raises :class:`WorkerCrashError` with its exit status or signal and the first lines of what it
  wrote to stderr (Python's faulthandler names the call). Both are :class:`WorkerError`, an
  :class:`cosim.errors.FMIStatusError` with status fmi2Fatal and its time set (the classes live
  in :mod:`cosim.errors`), so the master treats them as a fatal FMU error: it stops, records
  nothing more, and writes what it has.
* The worker dies with its parent (``PR_SET_PDEATHSIG`` on Linux: the master's zygote, which ends with
  the master, or the master) and exits when the socket closes.

:func:`slave_factory_for` chooses per component: the SSP annotation
``<ssc:Annotation type="org.wetclutch.cosim"><wc:Isolation process="true" timeout="10"/>``
(see :mod:`cosim.ssp.ssp_read`), or the run's ``isolate`` option (``"all"`` or component names) with
``step_timeout``.
"""
from __future__ import annotations

import logging
import os
import pickle
import signal
import socket
import subprocess
import sys
import time as _time
from functools import cached_property
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from ..files.tempdirs import TEMP
from ..errors import (CosimError, FMIStatusError, SlaveError, SystemStructureError, WorkerCrashError, WorkerError,
                      WorkerTimeoutError)
from .fmu_description import FMUDescription, describe_fmu
from .fmi_logging import function_name
from .interface_choice import local_slave
from ..stop import SIGNALLED, StopSignal
from .me_integration import lost_record
from .slave import KINDS, Capabilities, Slave
from ..ssp.ssd_values import MAX_TIMEOUT
from .worker_server import BLOCK_ORDER
from .worker_zygote import start_worker

__all__ = ["WorkerSlave", "IsolatedMESlave", "WorkerError", "WorkerCrashError", "WorkerTimeoutError",
           "slave_factory_for", "max_workers", "DEFAULT_STEP_TIMEOUT", "DEFAULT_STARTUP_TIMEOUT",
           "DEFAULT_MAX_WORKERS"]

log = logging.getLogger("cosim.fmi.worker")

#: seconds one FMI call of an isolated FMU may take
DEFAULT_STEP_TIMEOUT = 60.0
#: seconds for starting a worker (Python, numpy, FMPy, loading the FMU) and for fmi2Instantiate
DEFAULT_STARTUP_TIMEOUT = 60.0
#: seconds between two looks at the stop signal while the master waits for a worker (a wait ends
#: as soon as the answer arrives; this only bounds how late a signal is seen)
SIGNAL_POLL_S = 0.05
#: worker processes one run may start (one per isolated component); a system file or ``--isolate``
#: asking for more is refused before any is started. Override with COSIM_MAX_WORKERS.
DEFAULT_MAX_WORKERS = 16

_FUNCTION = {"instantiate": "fmi2Instantiate", "setup": "fmi2SetupExperiment",
             "enter": "fmi2EnterInitializationMode", "exit": "fmi2ExitInitializationMode",
             "set": "fmi2Set*", "get": "fmi2Get*", "bind": "bind", "step": "fmi2DoStep",
             "sync": "fmi2Get* (outputs)", "get_state": "fmi2GetFMUstate", "set_state": "fmi2SetFMUstate",
             "free_state": "fmi2FreeFMUstate", "terminate": "fmi2Terminate", "free": "fmi2FreeInstance",
             "load": "loading the FMU", "log": "reading the FMU log",
             "record": "reading the ME solver record"}


def _zygote_log():
    """The stderr file of a worker zygote (:mod:`cosim.fmi.worker_zygote`): a temporary of this process."""
    fd, _ = TEMP.mkstemp("worker_zygote", suffix=".log")
    return os.fdopen(fd, "w+b")


def _signal_name(rc: int) -> str:
    try:
        return signal.Signals(-rc).name
    except ValueError:
        return f"signal {-rc}"


class WorkerSlave(Slave):
    """One FMU in its own worker process (see the module docstring)."""

    @cached_property
    def capabilities(self) -> Capabilities:
        """Those of its description, in a worker process (no compiled loop)."""
        return Capabilities.of(self.description, isolated=True)

    def __init__(self, name: str, path: str | os.PathLike, description: FMUDescription | None = None,
                 timeout: float | None = None, startup_timeout: float | None = None):
        from multiprocessing.connection import Connection

        self.name = name
        self.description = description or describe_fmu(path)
        self.path = str(path)
        self.timeout = float(timeout if timeout is not None else DEFAULT_STEP_TIMEOUT)
        self.startup_timeout = max(self.timeout, float(startup_timeout if startup_timeout is not None
                                                       else DEFAULT_STARTUP_TIMEOUT))
        self._dead: WorkerError | None = None
        self._log: list[str] = []
        self._pending: bytes | None = None
        self._fresh = False
        self._t = 0.0
        self._in: list[tuple[str, np.ndarray]] = []
        self._out: list[tuple[str, np.ndarray]] = []
        self._out_bytes = 0
        self._terminated = False
        self._left = None             # an ME slave's left limits from the last step's reply
        self.calls = 0
        parent, child = socket.socketpair()
        fd, self._stderr_path = TEMP.mkstemp(f"worker_{name}", suffix=".log")
        self._stderr = os.fdopen(fd, "w+b")
        env = dict(os.environ)
        # the folder holding the top-level package (this module is __name__'s last part)
        pkg_root = str(Path(__file__).resolve().parents[len(__name__.split(".")) - 1])
        env["PYTHONPATH"] = pkg_root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
        env.setdefault("PYTHONFAULTHANDLER", "1")
        env["PYTHONSAFEPATH"] = "1"   # with -P: the working directory is never on the worker's sys.path
        try:
            self._proc = start_worker([sys.executable, "-P"], env, child.fileno(), self._stderr, _zygote_log,
                                      self.startup_timeout)
        except OSError as e:
            parent.close()
            child.close()
            self._stderr.close()
            TEMP.remove(self._stderr_path)
            raise SlaveError(f"component '{name}': cannot start the worker process: {e}", name) from e
        child.close()
        self._conn = Connection(parent.detach())
        try:
            unzip = self._call("load", name, self.path, self.description, timeout=self.startup_timeout)
        except CosimError:
            self.free()               # stops the worker, removes the stderr log
            raise
        TEMP.register(unzip)          # also when the worker is killed

    # ---- the pipe
    def _call(self, op: str, *args, timeout: float | None = None, time: float | None = None):
        if self._dead is not None:
            raise self._dead
        msg = pickle.dumps((op, self._pending, args), protocol=pickle.HIGHEST_PROTOCOL)
        self._pending = None
        self.calls += 1
        t = self._t if time is None else time
        limit = self.timeout if timeout is None else timeout
        try:
            self._conn.send_bytes(msg)
            if not self._answered(op, limit, t):
                self._kill()
                raise self._set_dead(WorkerTimeoutError(
                    f"component '{self.name}': {self._what(op)} did not return within {limit:g} s at "
                    f"t = {t:.9g} s{self._step_text(op, args)}; the FMU's worker process was killed "
                    f"(time-out per call: --step-timeout or wc:Isolation timeout)",
                    self.name, self._what(op), t, self._proc.returncode, self._log))
            data = self._conn.recv_bytes()
        except (EOFError, OSError):
            raise self._crashed(op, args, t) from None
        status, payload = pickle.loads(data)
        if status == 0:
            return payload
        raise self._decode(payload)

    def _answered(self, op: str, limit: float, t: float) -> bool:
        """Wait up to ``limit`` [s] for the worker's answer to ``op``: True when it is there. The
        worker ignores stop signals (the master decides), so the master looks at its own while it
        waits: a stop signal (:data:`cosim.lifecycle.SIGNALLED`) kills the worker, whose call can
        neither be finished nor undone, and raises :class:`cosim.lifecycle.StopSignal`; the run then
        ends at the start of the step it was in, as in process."""
        deadline = _time.monotonic() + limit
        while True:
            left = deadline - _time.monotonic()
            if self._conn.poll(min(max(left, 0.0), SIGNAL_POLL_S)):
                return True
            if SIGNALLED.signum is not None:
                self._kill()
                self._set_dead(WorkerError(f"component '{self.name}': its worker process was stopped during "
                                           f"{self._what(op)} at t = {t:.9g} s by a stop signal", self.name,
                                           self._what(op), t, self._proc.returncode, self._log))
                raise StopSignal(SIGNALLED.signum)
            if left <= 0:
                return False

    def _what(self, op: str) -> str:
        """The FMI function of the worker call ``op``, named as this component's FMI version names it."""
        return function_name(_FUNCTION.get(op, op), self.description)

    @staticmethod
    def _step_text(op: str, args) -> str:
        if op == "step":
            return f" (step from t = {args[0]:.9g} s by h = {args[1]:.9g} s)"
        return ""

    def _crashed(self, op: str, args, t: float) -> WorkerError:
        rc = None
        try:
            rc = self._proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            self._kill()
            rc = self._proc.returncode
        if rc is None:
            how = "closed its pipe"
        elif rc < 0:
            how = f"died of {_signal_name(rc)}" + (" (a crash in the FMU's code)" if -rc in (
                signal.SIGSEGV, signal.SIGBUS, signal.SIGILL, signal.SIGFPE, signal.SIGABRT) else "")
        else:
            how = f"exited with status {rc}"
        detail = self._stderr_tail()
        return self._set_dead(WorkerCrashError(
            f"component '{self.name}': the FMU's worker process {how} during {self._what(op)} at "
            f"t = {t:.9g} s{self._step_text(op, args)}" + (f"; worker stderr: {detail}" if detail else ""),
            self.name, self._what(op), t, rc, self._log))

    def _set_dead(self, e: WorkerError) -> WorkerError:
        self._dead = e
        try:
            self._conn.close()
        except OSError:
            pass
        return e

    def _kill(self) -> None:
        if self._proc.poll() is None:
            try:
                self._proc.kill()
            except OSError:
                pass
        try:
            self._proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            pass

    def _stderr_tail(self, n: int = 4) -> str:
        try:
            self._stderr.flush()
            text = Path(self._stderr_path).read_text(errors="replace")
        except OSError:
            return ""
        lines = [line.strip() for line in text.splitlines() if line.strip()]
        fatal = [i for i, line in enumerate(lines) if line.startswith("Fatal Python error")]
        if fatal:
            i = fatal[0]
            frames = [line for line in lines[i:] if line.startswith("File ")]
            return " | ".join([lines[i]] + frames[:2])
        return " | ".join(lines[-n:])

    def _decode(self, payload: dict) -> CosimError:
        self._log = list(payload.get("fmu_log") or self._log)
        kind = payload.get("type")
        if kind == "FMIStatusError":
            return FMIStatusError(payload["message"], payload["component"] or self.name, payload["function"],
                                  payload["status"], payload.get("variable"), payload.get("time"),
                                  payload.get("fmu_log") or ())
        if payload.get("cosim"):
            cls = SlaveError if kind != "CosimError" else CosimError
            return cls(payload["message"], payload.get("component") or self.name, payload.get("variable"),
                       payload.get("time"))
        return SlaveError(f"component '{self.name}': the worker failed: {kind}: {payload['message']}",
                          self.name)

    # ---- lifecycle
    def instantiate(self, logging_on: bool = False) -> None:
        self._call("instantiate", logging_on, timeout=self.startup_timeout)

    def setup_experiment(self, start_time: float, stop_time: float | None = None,
                         tolerance: float | None = None) -> None:
        """As :meth:`cosim.fmi.slave.FMUSlave.setup_experiment` (the worker's FMUSlave checks ``tolerance``)."""
        self._t = float(start_time)
        self._call("setup", start_time, stop_time, tolerance)

    def enter_initialization_mode(self) -> None:
        self._fresh = False
        self._call("enter")

    def exit_initialization_mode(self) -> None:
        self._fresh = False
        self._call("exit")

    def terminate(self) -> None:
        if self._dead is None and not self._terminated:
            self._terminated = True
            self._call("terminate")

    def free(self) -> None:
        if self._dead is None:
            try:
                self._call("free", timeout=min(self.timeout, 10.0))
            except CosimError as e:
                log.debug("component '%s': freeing in the worker: %s", self.name, e)
        try:
            if self._dead is None:
                self._conn.close()
            self._proc.wait(timeout=5.0)
        except (OSError, subprocess.TimeoutExpired):
            self._kill()
        if self._dead is None:
            self._dead = WorkerError(f"component '{self.name}': the worker process was stopped", self.name,
                                     "free", self._t)
        self._forward_stderr()

    def _forward_stderr(self) -> None:
        try:
            self._stderr.close()
            text = Path(self._stderr_path).read_text(errors="replace")
        except OSError:
            return
        finally:
            TEMP.remove(self._stderr_path)
        logger = logging.getLogger(f"cosim.fmu.{self.name}")
        for line in text.splitlines()[-50:]:
            if line.strip():
                logger.info("worker: %s", line)

    def __del__(self):
        proc = getattr(self, "_proc", None)
        if proc is not None and proc.poll() is None:
            try:
                proc.kill()
                proc.wait(timeout=1.0)
            except Exception:
                pass

    # ---- generic access
    def set_values(self, kind: str, vrs: Sequence[int], values: Sequence[Any]) -> None:
        if len(vrs):
            self._fresh = False
            self._call("set", kind, [int(r) for r in vrs], list(values))

    def get_values(self, kind: str, vrs: Sequence[int]) -> list:
        if not len(vrs):
            return []
        return self._call("get", kind, [int(r) for r in vrs])

    # ---- the hot path
    def bind(self, inputs, outputs) -> None:
        self._bound = (inputs, outputs)
        spec_in, spec_out = {}, {}
        self._in, self._out = [], []
        for table, spec, target in ((inputs, spec_in, self._in), (outputs, spec_out, self._out)):
            for kind in BLOCK_ORDER:
                if kind not in table:
                    continue
                vrs, buf = table[kind]
                if len(vrs) == 0:
                    continue
                if buf.dtype != KINDS[kind] or not buf.flags["C_CONTIGUOUS"] or len(buf) != len(vrs):
                    raise ValueError(f"{self.name}: {kind} buffer must be a contiguous {KINDS[kind]} array "
                                     f"of length {len(vrs)}")
                spec[kind] = [int(r) for r in vrs]
                target.append((kind, buf))
        self._out_bytes = sum(b.nbytes for _, b in self._out)
        self._call("bind", spec_in, spec_out)

    def write_inputs(self) -> None:
        if self._in:
            self._pending = b"".join(buf.tobytes() for _, buf in self._in) if len(self._in) > 1 \
                else self._in[0][1].tobytes()
            self._fresh = False

    def _store(self, data: bytes) -> None:
        off = 0
        for kind, buf in self._out:
            n = buf.nbytes
            buf[:] = np.frombuffer(data, dtype=buf.dtype, count=len(buf), offset=off)
            off += n

    def do_step(self, t: float, h: float) -> bool:
        self._t = t
        ok, data, self._left = self._call("step", t, h, time=t)
        if ok:
            self._outputs = data
            self._fresh = True
            self._t = t + h
        else:
            self.last_successful_time = data      # the worker sends it in place of the outputs
            self._fresh = False
            if data is not None:
                self._t = data
        return ok

    def read_outputs(self) -> None:
        if not self._out:
            return
        if not self._fresh:
            self._outputs = self._call("sync")
            self._fresh = True
        self._store(self._outputs)

    # ---- FMU state
    def get_state(self) -> Any:
        return self._call("get_state")

    def set_state(self, state: Any) -> None:
        self._fresh = False
        self._call("set_state", state)

    def free_state(self, state: Any) -> None:
        if state is not None and self._dead is None:
            self._call("free_state", state)

    def recent_log(self) -> list[str]:
        if self._dead is None:
            try:
                self._log = self._call("log")
            except CosimError:
                pass
        return list(self._log)

    @property
    def pid(self) -> int:
        return self._proc.pid

    def __repr__(self) -> str:
        return f"WorkerSlave({self.name!r}, {self.path!r}, pid {self._proc.pid})"


class IsolatedMESlave(WorkerSlave):
    """A Model Exchange component in its own worker process (a Model Exchange
    :class:`cosim.fmi.slave.FMUSlave` there): what the master asks an in-process one beyond the core
    of the :class:`Slave` interface."""

    def __init__(self, *args, **kwargs):
        self._record: dict | None = None
        self.left_time: float | None = None       # as ModelExchangeIntegration.left_time
        super().__init__(*args, **kwargs)

    def do_step(self, t: float, h: float) -> bool:
        ok = super().do_step(t, h)
        self.left_time = self._t if self._left is not None else None
        return ok

    def set_max_step(self, max_step: float) -> None:
        """As :meth:`cosim.fmi.slave.FMUSlave.set_max_step`, in the worker."""
        self._call("max_step", max_step)

    def set_me_limits(self, limits) -> None:
        """As :meth:`cosim.fmi.slave.FMUSlave.set_me_limits`, in the worker."""
        self._call("me_limits", limits)

    def record(self) -> dict:
        """:meth:`cosim.fmi.slave.FMUSlave.record` of the worker's slave: asked of the worker while it
        runs, else the one taken when it was freed; after a crash of the worker, what the master
        knows (solver and tolerance; the statistics and the event log are lost with the process)."""
        if self._dead is None:
            try:
                self._record = self._call("record")
            except CosimError as e:
                log.debug("component '%s': the ME record from the worker: %s", self.name, e)
        if self._record is not None:
            return self._record
        return lost_record(str(self._dead))

    def left_limits(self, t: float):
        """:meth:`cosim.fmi.slave.FMUSlave.left_limits` of the worker's slave after its last step
        (sent with the step's reply: no round trip)."""
        left = self._left
        return left if left is not None and abs(self._t - t) <= 1e-13 * max(1.0, abs(t)) else None

    def set_state(self, state) -> None:
        self._left = self.left_time = None
        super().set_state(state)

    def free(self) -> None:
        if self._dead is None:
            self.record()                 # kept for run.json, written after the slaves are freed
        super().free()


# ---- choosing the slave per component -------------------------------------------------------------------

class _Factory:
    """``f(name, path, description) -> Slave``: a WorkerSlave for the isolated components."""

    def __init__(self, isolated: dict[str, float]):
        self.isolated = isolated

    def __call__(self, name: str, path, description) -> Slave:
        if name in self.isolated:
            cls = IsolatedMESlave if description.interface == "ModelExchange" else WorkerSlave
            return cls(name, path, description, timeout=self.isolated[name])
        return local_slave(name, path, description)


def slave_factory_for(system, isolate: str | Iterable[str] | None = None,
                      step_timeout: float | None = None) -> _Factory:
    """The slave factory of a run of ``system``: which components run in a worker process.

    A component is isolated if its SSP annotation says ``process="true"``, or ``isolate`` is
    ``"all"`` (or ``True``), or names it (an iterable or a comma-separated string; ``"none"``
    isolates nothing, not even annotated components). Its per-call time-out is ``step_timeout``
    if given, else the annotation's ``timeout``, else :data:`DEFAULT_STEP_TIMEOUT`. More isolated
    components than :func:`max_workers` allows: :class:`SystemStructureError` (nothing started).
    """

    names = [c.name for c in system.components]
    if step_timeout is not None and not 0 < float(step_timeout) <= MAX_TIMEOUT:
        raise ValueError(f"the step time-out must be positive and at most {MAX_TIMEOUT:g} s, got {step_timeout!r}")
    chosen: set[str] = set()
    none = False
    if isolate is True or (isinstance(isolate, str) and isolate.strip().lower() == "all"):
        chosen = set(names)
    elif isinstance(isolate, str) and isolate.strip().lower() == "none":
        none = True
    elif isolate:
        items = [x.strip() for x in (isolate.split(",") if isinstance(isolate, str) else isolate)]
        items = [x for x in items if x]
        unknown = [x for x in items if x not in names]
        if unknown:
            raise SystemStructureError(f"--isolate names unknown component(s) {', '.join(unknown)} "
                                       f"(components: {', '.join(names)})", unknown[0])
        chosen = set(items)
    isolated: dict[str, float] = {}
    for c in system.components:
        if none:
            break
        if c.name in chosen or getattr(c, "isolate", None):
            if c.name not in chosen and getattr(c, "isolate", None) is False:
                continue
            timeout = step_timeout if step_timeout is not None else getattr(c, "step_timeout", None)
            isolated[c.name] = float(timeout if timeout is not None else DEFAULT_STEP_TIMEOUT)
            if not 0 < isolated[c.name] <= MAX_TIMEOUT:
                raise SystemStructureError(f"component '{c.name}': the time-out {timeout!r} s must be positive and at "
                                           f"most {MAX_TIMEOUT:g} s", c.name)
    if step_timeout is not None and not isolated:
        log.warning("--step-timeout applies to isolated components only (--isolate or wc:Isolation), and "
                    "none is isolated")
    limit = max_workers()
    if len(isolated) > limit:
        source = f" of {system.source_file}" if getattr(system, "source_file", None) else ""
        raise SystemStructureError(
            f"the run{source} would start {len(isolated)} worker processes (one per isolated component: "
            f"wc:Isolation or --isolate), more than the limit of {limit}; isolate fewer components "
            f"(--isolate A,B or none) or set COSIM_MAX_WORKERS to raise the limit")
    return _Factory(isolated)


def max_workers() -> int:
    """The most worker processes a run may start: COSIM_MAX_WORKERS, else :data:`DEFAULT_MAX_WORKERS`."""
    text = os.environ.get("COSIM_MAX_WORKERS", "").strip()
    if not text:
        return DEFAULT_MAX_WORKERS
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise ValueError(f"COSIM_MAX_WORKERS={text!r}: give a whole number of worker processes (0 or more)")
    return value
