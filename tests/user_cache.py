"""The test session's own cache folder, kept from one session to the next, never inside the
checkout nor among the user's files: ``<the system's temporary folder>/wetclutch-tests-<uid>``
(``tempfile.gettempdir()``: emptied with the temporary folder, e.g. at a reboot). tests/conftest.py
keeps there what Python and hypothesis would otherwise keep in the checkout (``__pycache__``,
``.hypothesis/``) and would have to make again in every session: the bytecode when
``PYTHONDONTWRITEBYTECODE`` keeps it out of the checkout, and hypothesis's storage (its example
database and the constants it reads from the project's modules, each cached by the source's hash).
"""
from __future__ import annotations

import os
import stat
import tempfile


def folder(name: str, fallback: str) -> str:
    """The cache's subfolder ``name``, created private to the user; ``fallback`` (a folder of the
    session's own) when it cannot be made or is not the user's own (its files would be run or read by
    the tests)."""
    base = os.path.join(tempfile.gettempdir(), f"wetclutch-tests-{os.getuid()}")
    path = os.path.join(base, name)
    try:
        for folder_path in (base, path):
            os.makedirs(folder_path, mode=0o700, exist_ok=True)
        sts = [os.lstat(base), os.lstat(path)]
    except OSError:
        return fallback
    if any(st.st_uid != os.getuid() or st.st_mode & 0o022 or not stat.S_ISDIR(st.st_mode) for st in sts):
        return fallback        # another user's (or a link planted in the shared temporary folder)
    return path
