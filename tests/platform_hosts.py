"""The C test hosts (tests/c_host/host.c: FMI 2.0; tests/c_host_fmi3/host3.c: FMI 3.0) built for
another platform and run there by emulation: x86-64 Windows under wine (one wine prefix and one
persistent wineserver for the whole session, started in the background by :func:`wine_session`), aarch64 Linux under
qemu-user with Debian's aarch64 glibc as its sysroot. The hosts are cross-compiled with the same
toolchain as the FMU binaries (:mod:`fmu.standalone.toolchain`: ``python -m ziglang cc``).

The tools come from Debian (``wine``, ``wine64``, ``qemu-user``, ``libc6-arm64-cross``; .ci/run
installs them). Without one, a test fails under CI (``CI=true``: a skipped check proves nothing) and
is skipped elsewhere, with the install command in the message.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import threading
from pathlib import Path

import pytest

from fmu.standalone import zig_cache
from fmu.standalone.toolchain import ZIG_TARGETS, zig_cc

HOSTS = {2: Path(__file__).resolve().parent / "c_host" / "host.c",
         3: Path(__file__).resolve().parent / "c_host_fmi3" / "host3.c"}
#: Debian's aarch64 glibc (libc6-arm64-cross): the dynamic linker and libraries the aarch64 host needs
AARCH64_SYSROOT = Path("/usr/aarch64-linux-gnu")
TIMEOUT_S = 300
APT = {"wine": "wine wine64", "wineserver": "wine wine64", "qemu-aarch64": "qemu-user"}


def missing(what: str, install: str) -> None:
    """Fail under CI, skip elsewhere: ``what`` is not installed (``install`` is the apt-get line)."""
    text = f"{what} is not installed: apt-get install -y {install} (as .ci/run does)"
    if os.environ.get("CI", "").lower() == "true":
        pytest.fail(text)
    pytest.skip(text)


def tool(name: str) -> str:
    """The executable ``name`` (wine, wineserver, qemu-aarch64) on PATH, else :func:`missing`."""
    exe = shutil.which(name) or shutil.which(name, path="/usr/lib/wine")
    if exe is None:
        missing(name, APT[name])
    return exe


def build_host(fmi_version: int, platform: str, out_dir: Path) -> Path:
    """Compile the C host of ``fmi_version`` for ``platform`` (a platform tuple) into ``out_dir``
    (in the staged folder of :mod:`fmu.standalone.zig_cache`: a host compiled before is zig's cached one)."""
    name = f"host{fmi_version}-{platform}{'.exe' if 'windows' in platform else ''}"
    with zig_cache.staged([HOSTS[fmi_version]], [HOSTS[2].parent]) as ((source,), (shared,), work):
        built = work / name
        built.unlink(missing_ok=True)
        cmd = [*zig_cc(), "-target", ZIG_TARGETS[platform], "-std=gnu11", "-O2", "-Wall", f"-I{shared}", "-o",
               str(built), str(source), *([] if "windows" in platform else ["-ldl"])]
        subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=900, cwd=work)
        return Path(shutil.copy(built, out_dir / name))


def windows_path(path: Path) -> str:
    """``path`` as a Windows program under wine sees it (drive Z: is the Unix root)."""
    return "Z:" + str(Path(path).resolve()).replace("/", "\\")


class Wine:
    """One wine prefix with a persistent wineserver: each :meth:`run` then starts in about a second.

    Wine's background processes (services.exe, winedevice.exe) live as long as the server and inherit
    the standard streams of the program that started them: a program's output goes through files, so
    that waiting for it ends when it exits, not when the server does."""

    def __init__(self, prefix: Path):
        self.wine, self.server = tool("wine"), tool("wineserver")
        self.work = prefix.parent
        self.env = {**os.environ, "WINEPREFIX": str(prefix), "WINEDEBUG": "-all",
                    "WINEDLLOVERRIDES": "mscoree,mshtml="}      # no Mono or Gecko installer dialogs
        prefix.mkdir(parents=True)
        subprocess.run([self.server, "-p"], env=self.env, check=True, timeout=60)
        boot = self.run(None, ["wineboot", "--init"], "")
        if boot.returncode != 0:
            raise RuntimeError(f"wineboot --init in {prefix} exited with {boot.returncode}: {boot.stderr[-2000:]}")

    def run(self, exe: Path | None, args: list[str], text: str) -> subprocess.CompletedProcess:
        """Run the Windows program ``exe`` (None: a program of wine's, ``args[0]``) with ``text`` as input."""
        paths = [self.work / name for name in ("stdin", "stdout", "stderr")]
        paths[0].write_text(text)
        with open(paths[0]) as fin, open(paths[1], "w") as fout, open(paths[2], "w") as ferr:
            proc = subprocess.run([self.wine, *([str(exe)] if exe else []), *args], stdin=fin, stdout=fout,
                                  stderr=ferr, env=self.env, timeout=TIMEOUT_S)
        return subprocess.CompletedProcess(proc.args, proc.returncode, paths[1].read_text(), paths[2].read_text())

    def close(self) -> None:
        subprocess.run([self.server, "-k"], env=self.env, timeout=60)


class WineBoot:
    """A :class:`Wine` in a fresh prefix, made in a background thread (``wineboot --init``: seconds,
    much of it waiting for wine's services), so that it overlaps what runs meanwhile; :meth:`get`
    waits for it and raises what its making raised (a missing wine: skip, or fail under CI)."""

    def __init__(self, prefix: Path):
        self.prefix, self._made = prefix, None
        self._thread = threading.Thread(target=self._make, name="wineboot", daemon=True)
        self._thread.start()

    def _make(self) -> None:
        try:
            self._made = Wine(self.prefix)
        except BaseException as exc:          # pytest's skip / fail too: raised again by get()
            self._made = exc

    def get(self) -> Wine:
        self._thread.join()
        if isinstance(self._made, BaseException):
            raise self._made
        return self._made

    def close(self) -> None:
        """End the server (also of a prefix whose initialization failed half-way)."""
        self._thread.join()
        if isinstance(self._made, Wine):
            self._made.close()
        elif self.prefix.is_dir():
            subprocess.run([shutil.which("wineserver") or "wineserver", "-k"], timeout=60,
                           env={**os.environ, "WINEPREFIX": str(self.prefix)})


def wine_session(tmp_path_factory):
    """The generator of a session fixture: a :class:`WineBoot` started now, its server ended after."""
    boot = WineBoot(tmp_path_factory.mktemp("wine") / "prefix")
    try:
        yield boot
    finally:
        boot.close()


def run_aarch64(exe: Path, args: list[str], text: str) -> subprocess.CompletedProcess:
    """Run the aarch64 Linux program ``exe`` under qemu-user."""
    qemu = tool("qemu-aarch64")
    if not (AARCH64_SYSROOT / "lib" / "ld-linux-aarch64.so.1").is_file():
        missing("Debian's aarch64 glibc", "libc6-arm64-cross")
    return subprocess.run([qemu, "-L", str(AARCH64_SYSROOT), str(exe), *args], input=text, capture_output=True,
                          text=True, timeout=TIMEOUT_S)


def output_lines(proc: subprocess.CompletedProcess, what: str) -> list[str]:
    """The host's output lines (Windows line ends read as Unix ones); its exit status must be 0."""
    assert proc.returncode == 0, f"{what} exited with {proc.returncode}:\n{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}"
    return [line.rstrip("\r") for line in proc.stdout.splitlines()]
