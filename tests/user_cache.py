"""The test session's own cache folder, kept from one session to the next, never inside the
checkout: ``$XDG_CACHE_HOME/wetclutch-tests`` (else ``~/.cache/wetclutch-tests``). tests/conftest.py
keeps there what Python and hypothesis would otherwise keep in the checkout (``__pycache__``,
``.hypothesis/``) and would have to make again in every session: the bytecode when
``PYTHONDONTWRITEBYTECODE`` keeps it out of the checkout, and hypothesis's storage (its example
database and the constants it reads from the project's modules, each cached by the source's hash).
"""
from __future__ import annotations

import os


def folder(name: str, fallback: str) -> str:
    """The cache's subfolder ``name``, created private to the user; ``fallback`` (a folder of the
    session's own) when it cannot be made or is not the user's own (its files would be run or read by
    the tests)."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    path = os.path.join(base, "wetclutch-tests", name)
    try:
        os.makedirs(path, mode=0o700, exist_ok=True)
        st = os.stat(path)
    except OSError:
        return fallback
    if st.st_uid != os.getuid() or st.st_mode & 0o022:
        return fallback
    return path
