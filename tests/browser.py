"""A page opened in headless Chromium (Debian's ``chromium``, installed by .ci/run): the DOM after the
page's scripts ran, the requests the page made, and a screenshot, all three from one launch.

Each call gets a new profile folder; every host name resolves to nothing (``--host-resolver-rules``),
so nothing leaves the machine, and Chromium's net log tells the page's own requests (made for a
``file://`` page: ``network_isolation_key`` ``file://...``, ``initiator`` ``null``) from the browser's
background ones (``initiator`` "not an origin"). :func:`figure_of` reads the figure a plotly page
draws (its traces' arrays decoded by :func:`values_of`).
"""
from __future__ import annotations

import base64
import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--host-resolver-rules=MAP * ~NOTFOUND", "--window-size=1400,1400"]
TIMEOUT_S = 120


def chromium() -> str:
    """The Chromium executable; a test fails (not skips) without it: .ci/run installs it."""
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        pytest.fail("no chromium on PATH: apt-get install -y chromium (as .ci/run does)")
    return exe


def _run(page: Path, work: Path, extra: list[str]) -> subprocess.CompletedProcess:
    work.mkdir(parents=True, exist_ok=True)
    profile = work / f"profile-{len(list(work.glob('profile-*')))}"
    return subprocess.run([chromium(), *FLAGS, f"--user-data-dir={profile}", *extra, page.resolve().as_uri()],
                          capture_output=True, text=True, timeout=TIMEOUT_S, check=True)


def page_requests(net_log: Path) -> list[str]:
    """The URLs a page asked for over the network, from a Chromium net log."""
    log = json.loads(net_log.read_text())
    start = log["constants"]["logEventTypes"]["URL_REQUEST_START_JOB"]
    urls = []
    for event in log["events"]:
        p = event.get("params") or {}
        if event["type"] == start and "url" in p and (p.get("initiator") != "not an origin"
                                       or str(p.get("network_isolation_key", "")).startswith("file://")):
            urls.append(p.get("url"))
    return urls


def render(page: Path, work: Path, budget_ms: int = 10_000) -> tuple[str, list[str]]:
    """(the DOM of ``page`` after ``budget_ms`` of virtual time, the URLs it requested)."""
    dom, requests, _ = render_with_screenshot(page, work, None, budget_ms)
    return dom, requests


def render_with_screenshot(page: Path, work: Path, png: Path | None,
                           budget_ms: int = 10_000) -> tuple[str, list[str], Path | None]:
    """:func:`render` and, unless ``png`` is None, a PNG of the page (1400 x 1400 px) at the same
    moment, in one launch: Chromium's headless mode runs ``--dump-dom`` and ``--screenshot``
    together once the virtual time has run out (checked with Debian's chromium 156)."""
    net_log = work / "net-log.json"
    shot = [] if png is None else [f"--screenshot={png}"]
    dom = _run(page, work, [f"--virtual-time-budget={budget_ms}", f"--log-net-log={net_log}", "--dump-dom",
                            *shot]).stdout
    if png is not None and not png.is_file():
        pytest.fail(f"chromium wrote no screenshot {png} (does its headless mode not take --dump-dom and "
                    "--screenshot together?)")
    return dom, page_requests(net_log), png


def figure_of(page: str) -> dict:
    """The figure the page hands to Plotly.newPlot (its data and layout)."""
    at = page.rindex("Plotly.newPlot(")                         # the page's call, after plotly.js
    rest = page[at + len("Plotly.newPlot("):]
    rest = rest[rest.index(",") + 1:].lstrip()                  # after the div's id
    dec = json.JSONDecoder()
    data, end = dec.raw_decode(rest)
    layout, _ = dec.raw_decode(rest[end:].lstrip(" ,"))
    return {"data": data, "layout": layout}


def values_of(spec) -> np.ndarray:
    """A plotly.js array: a list or a typed array ``{dtype, bdata}`` (base64)."""
    if isinstance(spec, dict):
        return np.frombuffer(base64.b64decode(spec["bdata"]), dtype=np.dtype(spec["dtype"]))
    return np.asarray(spec, dtype=float)
