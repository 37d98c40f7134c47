"""Where the test session keeps Python's bytecode when ``PYTHONDONTWRITEBYTECODE`` keeps it out of
the checkout (tests/conftest.py): a folder of the user's own cache (``$XDG_CACHE_HOME``, else
``~/.cache``), kept from one session to the next, never inside the checkout."""
from __future__ import annotations

import os
import sys


def folder(fallback: str) -> str:
    """The bytecode folder for this Python version (``.../wetclutch-tests/pycache-cpython-311``),
    created private to the user; ``fallback`` (the session's own build folder) when the cache
    folder cannot be made or is not the user's own (bytecode there would be run by the tests)."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    path = os.path.join(base, "wetclutch-tests", f"pycache-{sys.implementation.cache_tag}")
    try:
        os.makedirs(path, mode=0o700, exist_ok=True)
        st = os.stat(path)
    except OSError:
        return os.path.join(fallback, "pycache")
    if st.st_uid != os.getuid() or st.st_mode & 0o022:
        return os.path.join(fallback, "pycache")
    return path
