"""The isolated FMUs' worker processes forked from one clean process per master: :func:`start_worker`.

A worker (:mod:`cosim.fmi.worker_server`) started as ``python -P -m cosim.fmi.worker_server FD`` spends
about 0.2 s of CPU importing NumPy, FMPy and the master's FMI code before it loads its FMU; a run with
16 isolated components spent that 16 times. The master therefore starts one *zygote* the first time
it isolates a component: ``python -P -m cosim.fmi.worker_zygote FD``, started exactly as a worker was
(same interpreter, flags and environment, its own stderr log), which imports the worker's modules once
and forks a worker for each request. The master is never forked (it may hold threads, FMU instances
and locks); the zygote holds nothing but those modules and runs nothing but its request loop (the
idle thread pool OpenBLAS keeps is stopped and restarted around each fork by OpenBLAS itself).

The zygote's protocol, over a Unix socket pair of messages (``SOCK_SEQPACKET``, ``FD``), one request and
one reply at a time (the master's calls are serialized by :data:`_LOCK`), each request numbered and its
reply carrying the number (a reply its caller did not read, when it was interrupted, is skipped):

* ``spawn CWD`` with two file descriptors (``socket.send_fds``: the worker's socket and its stderr
  log): the zygote forks; the child points its stdout and stderr at the log, moves to ``CWD``, closes
  the zygote's socket and serves the FMU (:func:`cosim.fmi.worker_server.main`, which ignores the stop
  signals); the child first asks to die with its parent, the zygote (``PR_SET_PDEATHSIG``), and ends at
  once if the zygote ended before; the reply is ``pid N``;
* ``wait N T``: the reply is ``status S`` (``S`` as :attr:`subprocess.Popen.returncode`: -signal
  or the exit status) once child ``N`` has ended, within ``T`` seconds, else ``running``; the zygote
  reaps its children only here (and keeps their status), so a pid the master asks about or kills is
  never another process's;
* ``kill N``: SIGKILL to child ``N`` if it has not been reaped; the reply is ``ok``.

The zygote ends when its socket closes, which the kernel does when the master ends, however it ends
(not by ``PR_SET_PDEATHSIG``: that fires when the master's *thread* that started it ends, and the
zygote serves every thread); its workers die with it (theirs is set, to the zygote's one thread) and
with their own socket to the master. :func:`start_worker` gives a :class:`ZygoteWorker` (what
:class:`subprocess.Popen` gives for what :class:`cosim.fmi.worker.WorkerSlave` uses of it: ``pid``,
``returncode``, ``poll``, ``wait``, ``kill``). A worker sees the master's environment of its start: a
process keeps a zygote per environment its workers were started in (modules read some of it when
the zygote imports them), at most :data:`MAX_ZYGOTES`, idle until the master ends or a zygote of
another environment needs its place (the oldest one without workers goes); when all have workers, and
when a zygote cannot be started or fails a request (then for good, for its environment), the worker
is a plain ``python -P -m cosim.fmi.worker_server FD`` process, as it was before. A process forked from the master
(``os.fork``) closes the parent's zygote sockets and starts zygotes of its own.
"""
from __future__ import annotations

import contextlib
import itertools
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from typing import Iterator, Sequence

__all__ = ["ZygoteWorker", "start_worker", "shutdown", "main", "MAX_ZYGOTES"]

#: the master's calls to its zygotes, one at a time (a request and its reply); :func:`_locked` takes it
_LOCK = threading.Lock()
#: the thread holding :data:`_LOCK` (a call from a finalizer in that thread is refused, not deadlocked)
_owner: int | None = None


class _Busy(OSError):
    """A call to a zygote from inside another in the same thread (a finalizer run by the collector):
    refused, and nothing concluded from it."""


@contextlib.contextmanager
def _locked() -> Iterator[None]:
    global _owner
    if _owner == threading.get_ident():
        raise _Busy("a call to the worker zygote from inside another (a finalizer): refused")
    with _LOCK:
        _owner = threading.get_ident()
        try:
            yield
        finally:
            _owner = None


#: seconds between two looks at a child that has not ended yet (the zygote's ``wait``)
_POLL_S = 0.01


class _Zygote:
    """The master's end of a zygote process (module docstring)."""

    def __init__(self, command: Sequence[str], env: dict[str, str], stderr, timeout: float):
        parent, child = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)     # one message a request
        try:
            self.proc = subprocess.Popen([*command, str(child.fileno())], pass_fds=(child.fileno(),),
                                         stdin=subprocess.DEVNULL, stdout=stderr, stderr=stderr, env=env,
                                         close_fds=True)
        except OSError:
            parent.close()
            raise
        finally:
            child.close()
            stderr.close()                           # the zygote has its own
        self.sock = parent
        #: the pids of its workers whose end the master has not seen yet (a zygote without any can go)
        self.live: set[int] = set()
        self._numbers = itertools.count(1)
        self.sock.settimeout(timeout)                # the first reply waits for its imports

    def ask(self, text: str, fds: Sequence[int] = ()) -> str:
        """Send one request, return its reply (OSError, socket.timeout when the zygote is gone or stuck).
        Requests and replies carry a number: the reply of a request whose caller was interrupted before
        it read it (Ctrl-C) is skipped, never taken for the next one's."""
        number = next(self._numbers)
        socket.send_fds(self.sock, [f"{number} {text}".encode()], list(fds))
        while True:
            reply = self.sock.recv(256)
            if not reply:
                raise ConnectionError("the worker zygote closed its socket")
            got, _, rest = reply.decode().partition(" ")
            if int(got) == number:
                return rest
            if int(got) > number:
                raise ConnectionError(f"the worker zygote answered request {got}, not {number}")

    def close(self) -> None:
        """End the zygote (its socket closed, the process killed if it lives on) and with it its workers."""
        try:
            self.sock.close()
        finally:
            if self.proc.poll() is None:
                self.proc.kill()
            self.proc.wait()


#: this process's zygotes by the environment they were started with (at most :data:`MAX_ZYGOTES`)
_zygotes: dict[frozenset, _Zygote] = {}
#: zygotes one process keeps (one per environment its workers were started in; beyond, plain workers)
MAX_ZYGOTES = 4
#: the environments whose zygote could not be started or failed a request: their workers are plain ones
_failed: set[frozenset] = set()


def _forget_in_child() -> None:
    """After ``os.fork`` in the master: the child's zygotes are its own, started when it needs one (the
    parent's sockets are closed here, so that a zygote ends when the parent does)."""
    global _LOCK, _owner
    for zygote in _zygotes.values():
        try:
            zygote.sock.close()
        except OSError:
            pass
    _zygotes.clear()
    _failed.clear()
    _LOCK, _owner = threading.Lock(), None           # another thread of the parent may have held it


os.register_at_fork(after_in_child=_forget_in_child)


class ZygoteWorker:
    """A worker process forked by the zygote, as :class:`subprocess.Popen` is used of it."""

    def __init__(self, zygote: _Zygote, pid: int):
        self._zygote, self.pid, self.returncode = zygote, pid, None
        zygote.live.add(pid)

    def _ended(self, returncode: int) -> int:
        self.returncode = returncode
        self._zygote.live.discard(self.pid)
        return returncode

    def _ask(self, text: str) -> str:
        """The zygote's reply; OSError when it cannot answer (gone, or the interpreter shutting down)."""
        try:
            with _locked():
                return self._zygote.ask(text)
        except OSError:
            raise
        except Exception as exc:                # noqa: BLE001 - e.g. at interpreter exit, from __del__
            raise OSError(str(exc)) from exc

    def poll(self) -> int | None:
        return self.wait(timeout=0.0, raise_on_timeout=False)

    def wait(self, timeout: float | None = None, raise_on_timeout: bool = True) -> int | None:
        """The exit status once the worker has ended (-signal or the status), waiting at most
        ``timeout`` seconds (None: until it ends); :class:`subprocess.TimeoutExpired` after that. A
        zygote that is gone cannot say: the status is then -SIGKILL (its workers died with it)."""
        if self.returncode is not None:
            return self.returncode
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            left = 3600.0 if deadline is None else max(deadline - time.monotonic(), 0.0)
            try:
                reply = self._ask(f"wait {self.pid} {min(left, 1.0)}")
            except _Busy:                        # not known now: as if still running
                if raise_on_timeout:
                    raise subprocess.TimeoutExpired(f"worker {self.pid}", timeout) from None
                return None
            except OSError:
                return self._ended(-signal.SIGKILL)
            if reply.startswith("status "):
                return self._ended(int(reply.split()[1]))
            if deadline is not None and time.monotonic() >= deadline:
                if raise_on_timeout:
                    raise subprocess.TimeoutExpired(f"worker {self.pid}", timeout)
                return None

    def kill(self) -> None:
        if self.returncode is None:
            try:
                self._ask(f"kill {self.pid}")
            except OSError:
                pass


def start_worker(command: Sequence[str], env: dict[str, str], worker_fd: int, stderr, zygote_stderr,
                 timeout: float):
    """A worker serving the socket ``worker_fd``, its stdout and stderr to the file ``stderr``: forked
    by this process's zygote of the environment ``env`` (started now with ``command``, stderr to the
    file ``zygote_stderr``, when there is none; ``timeout`` [s] for its start), or, where the module
    docstring says, a plain ``command -m cosim.fmi.worker_server`` process. ``command``: the
    interpreter and its flags. ``zygote_stderr`` is kept open by the zygote only if one is started."""
    key = frozenset(env.items())
    with _locked():
        zygote = None if key in _failed else _zygotes.pop(key, None)   # put back last: the order of use
        if zygote is not None and zygote.proc.poll() is not None:
            zygote.close()                           # it died: a new one
            zygote = None
        elif zygote is not None:
            _zygotes[key] = zygote
        if zygote is None and key not in _failed and len(_zygotes) >= MAX_ZYGOTES:
            idle = next((k for k, z in _zygotes.items() if not z.live), None)
            if idle is not None:                     # the oldest one without workers makes room
                _zygotes.pop(idle).close()
        if zygote is None and key not in _failed and len(_zygotes) < MAX_ZYGOTES:
            try:
                zygote = _zygotes[key] = _Zygote([*command, "-m", __name__], env, zygote_stderr(), timeout)
            except OSError:
                _failed.add(key)
        if zygote is not None:
            try:
                reply = zygote.ask(f"spawn {os.getcwd()}", [worker_fd, stderr.fileno()])
                return ZygoteWorker(zygote, int(reply.split()[1]))
            except (OSError, ValueError, IndexError):
                _failed.add(key)                     # plain workers for this environment from now on
                _zygotes.pop(key, None)
                if not zygote.live:                  # one with workers ends with them (or the master)
                    zygote.close()
    return subprocess.Popen([*command, "-m", "cosim.fmi.worker_server", str(worker_fd)], pass_fds=(worker_fd,),
                            stdin=subprocess.DEVNULL, stdout=stderr, stderr=stderr, env=env, close_fds=True)


def shutdown() -> int:
    """End this process's zygotes that have no workers (they end with the process anyway): how many."""
    with _locked():
        idle = [key for key, zygote in _zygotes.items() if not zygote.live]
        for key in idle:
            _zygotes.pop(key).close()
    return len(idle)


# ---------------------------------------------------------------------------- the zygote process
def _serve_child(sock: socket.socket, fds: list[int], cwd: str, zygote: int) -> None:
    """In the forked child: become the worker of the socket ``fds[0]`` (stderr to ``fds[1]``); never returns.
    It dies with the zygote (pid ``zygote``), which may have ended before the child could ask for that."""
    code = 1
    try:
        from . import worker_server
        worker_server.die_with_parent()
        if os.getppid() != zygote:
            os._exit(1)
        sock.close()
        worker_fd, log_fd = fds
        os.dup2(log_fd, 1)
        os.dup2(log_fd, 2)
        os.close(log_fd)
        os.chdir(cwd)
        code = worker_server.main([str(worker_fd)])
        sys.stdout.flush()
        sys.stderr.flush()
    except BaseException:                     # noqa: BLE001 - whatever it is ends the child, on its log
        import traceback
        traceback.print_exc()
    finally:
        os._exit(code)


def _wait(children: set[int], reaped: dict[int, int], pid: int, timeout: float) -> str:
    """``status S`` of child ``pid`` once it has ended (within ``timeout`` [s]), else ``running``."""
    if pid in reaped:
        return f"status {reaped[pid]}"
    if pid not in children:
        return "error not a child"
    deadline = time.monotonic() + timeout
    while True:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            children.discard(pid)
            reaped[pid] = os.waitstatus_to_exitcode(status)
            return f"status {reaped[pid]}"
        if time.monotonic() >= deadline:
            return "running"
        time.sleep(_POLL_S)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m cosim.fmi.worker_zygote FD``: fork the workers the master asks for over ``FD``."""
    import faulthandler

    from . import worker_server           # the workers' modules, imported once here

    argv = list(sys.argv[1:] if argv is None else argv)
    faulthandler.enable()
    for sig in worker_server.MASTER_SIGNALS:        # the master's to handle, as a worker's
        signal.signal(sig, signal.SIG_IGN)
    sock = socket.socket(fileno=int(argv[0]))
    children: set[int] = set()
    reaped: dict[int, int] = {}
    me = os.getpid()
    while True:
        try:
            msg, fds, _, _ = socket.recv_fds(sock, 4096, 2)
        except OSError:
            break
        if not msg:
            break                                 # the master is gone: the workers die with this process
        number, _, request = msg.decode().partition(" ")
        op, _, rest = request.partition(" ")
        if op == "spawn":
            pid = os.fork()
            if pid == 0:
                _serve_child(sock, fds, rest, me)
            for fd in fds:
                os.close(fd)
            children.add(pid)
            reply = f"pid {pid}"
        elif op == "wait":
            pid, timeout = rest.split()
            reply = _wait(children, reaped, int(pid), float(timeout))
        elif op == "kill":
            if int(rest) in children:
                os.kill(int(rest), signal.SIGKILL)
            reply = "ok"
        else:
            reply = f"error unknown request {op!r}"
        try:
            sock.sendall(f"{number} {reply}".encode())
        except OSError:
            break                                 # the master is gone
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
