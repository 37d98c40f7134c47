"""The tests' cache kept between sessions (tests/user_cache.py): the references and the generated C of
this session are found there, and pruning removes only the old keys' entries of each name."""
import os
import time
from pathlib import Path

import user_cache


def test_the_session_keeps_references_and_generated_c_in_the_tests_cache():
    from fmu.standalone.c_cache import cache_dir
    from wetclutch import reference_cache
    assert os.path.realpath(reference_cache.CACHE_DIR) == user_cache.folder("references", "")
    assert cache_dir() == Path(user_cache.folder("standalone-c", ""))


def test_prune_keeps_the_newest_of_each_name_and_every_recent_entry(tmp_path):
    old = time.time() - 2 * user_cache.PRUNE_AGE_S
    names = [f"downshift-{i:02d}.pickle" for i in range(user_cache.PRUNE_KEEP + 3)]
    for i, name in enumerate(names):
        (tmp_path / name).write_bytes(b"r")
        os.utime(tmp_path / name, (old + i, old + i))
    (tmp_path / "HydraulicUnit-abc").mkdir()                     # a folder of generated C, old but alone
    (tmp_path / "HydraulicUnit-abc" / "HydraulicUnit_model.c").write_text("")
    os.utime(tmp_path / "HydraulicUnit-abc", (old, old))
    (tmp_path / ".downshift-00.lock").write_bytes(b"")           # a lock: never removed
    (tmp_path / "charging-new.pickle").write_bytes(b"r")
    for i in range(user_cache.PRUNE_KEEP + 1):                   # many, but recent: kept
        (tmp_path / f"charging-{i}.pickle").write_bytes(b"r")
    assert sorted(user_cache.prune(str(tmp_path))) == names[:3]
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith("downshift")) == names[3:]
    assert (tmp_path / "HydraulicUnit-abc" / "HydraulicUnit_model.c").is_file()
    assert (tmp_path / ".downshift-00.lock").is_file() and len(list(tmp_path.glob("charging-*"))) == 10
    assert user_cache.prune(str(tmp_path / "missing")) == []
