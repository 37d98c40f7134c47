"""Loading an FMU extracts what running it reads, not the whole archive (issue 26 item 6: a
standalone FMU carries tens of MB of generated C in ``sources/``), and the whole archive is
still checked: a hostile member where nothing is extracted is refused as before."""
from __future__ import annotations

import zipfile
from pathlib import Path

import pytest

from cosim.errors import CosimError
from cosim.files.safety import safe_extract, wanted
from cosim.fmi.fmi_binding import run_members
from cosim.fmi.slave import FMUSlave


def _with(src: Path, dst: Path, extra) -> Path:
    """A copy of the FMU ``src`` with the members ``extra`` ((name, bytes)) added."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for info in zin.infolist():
            zout.writestr(info, zin.read(info))
        for name, data in extra:
            zout.writestr(name, data)
    return dst


def _files(root: Path) -> set[str]:
    return {p.relative_to(root).as_posix() for p in root.rglob("*") if p.is_file()}


def test_wanted_names_folders_and_members():
    only = ("modelDescription.xml", "resources/", "binaries/linux64/")
    assert wanted("modelDescription.xml", only) and wanted("resources/a/b.txt", only)
    assert wanted("binaries/linux64/m.so", only)
    assert not wanted("binaries/win64/m.dll", only) and not wanted("resourcesX", only)
    assert not wanted("sources/m.c", only) and not wanted("modelDescription.xml.bak", only)
    assert wanted("anything", None)
    assert run_members("3.0")[-1].startswith("binaries/") and run_members("3.0") != run_members("2.0")


def test_loading_extracts_the_description_resources_and_this_platforms_binaries(c_fmus, tmp_path):  # noqa: F811
    src = c_fmus["gain"]
    with zipfile.ZipFile(src) as z:
        members = {i.filename for i in z.infolist() if not i.is_dir()}
    fmu = _with(src, tmp_path / "gain.fmu", [("sources/generated.c", b"/* big */\n" * 100_000),
                                             ("documentation/index.html", b"<html/>"),
                                             ("binaries/win64/gain.dll", b"MZ"),
                                             ("resources/table.txt", b"1 2 3")])
    s = FMUSlave("G", fmu)
    try:
        got = _files(Path(s.unzip_dir))
        expected = {m for m in members if wanted(m, run_members("2.0"))} | {"resources/table.txt"}
        assert got == expected
        assert "modelDescription.xml" in got and any(m.startswith("binaries/linux64/") for m in got)
        s.instantiate()                                  # and it runs: the gain, k = 2
        s.setup_experiment(0.0)
        s.enter_initialization_mode()
        s.exit_initialization_mode()
        s.set_values("Real", [1], [1.25])
        assert s.do_step(0.0, 1e-3)
        assert s.get_values("Real", [2]) == [2.5]
        s.terminate()
    finally:
        s.free()


@pytest.mark.parametrize("name, text", [("sources/../../evil.txt", "'..' part"),
                                        ("/tmp/evil-absolute.txt", "absolute path")])
def test_a_bad_member_that_would_not_be_extracted_is_still_refused(c_fmus, tmp_path, name, text):  # noqa: F811
    fmu = _with(c_fmus["gain"], tmp_path / "bad.fmu", [(name, b"pwned")])
    with pytest.raises(CosimError, match=text):
        safe_extract(fmu, tmp_path / "out", only=run_members("2.0"))
    assert not (tmp_path / "out").exists() or not _files(tmp_path / "out")    # nothing written
    with pytest.raises(CosimError, match=text):
        FMUSlave("G", fmu)
    assert not (tmp_path.parent / "evil.txt").exists()


def _rewritten(src: Path, dst: Path, edit) -> Path:
    """A copy of the FMU ``src`` whose modelDescription.xml is ``edit(its bytes)``."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for info in zin.infolist():
            data = zin.read(info)
            zout.writestr(info, edit(data) if info.filename == "modelDescription.xml" else data)
    return dst


def test_an_fmu_replaced_after_its_check_is_refused_unless_its_guid_is_the_same(c_fmus, tmp_path,  # noqa: F811
                                                                               monkeypatch):
    """The extracted modelDescription is the one checked: the same bytes load without a second
    parse; other bytes load only with the same guid (a new guid: the one-line GUID mismatch)."""
    from cosim.errors import SlaveError
    from cosim.fmi.fmu_description import describe_fmu
    import hashlib
    import re
    fmu = _rewritten(c_fmus["gain"], tmp_path / "gain.fmu", lambda b: b)
    checked = describe_fmu(fmu)
    with zipfile.ZipFile(fmu) as z:
        assert checked.xml_sha256 == hashlib.sha256(z.read("modelDescription.xml")).hexdigest()
    from cosim.fmi import fmi_binding

    def no_parse(*a, **k):
        raise AssertionError("the checked bytes parsed again")
    with monkeypatch.context() as m:
        m.setattr(fmi_binding, "parse_xml", no_parse)
        FMUSlave("G", fmu, description=checked).free()
    same_guid = _rewritten(c_fmus["gain"], tmp_path / "same.fmu", lambda b: b + b"\n<!-- edited -->\n")
    same_guid.replace(fmu)                               # other bytes, the same guid: still loads
    FMUSlave("G", fmu, description=checked).free()
    new_guid = _rewritten(c_fmus["gain"], tmp_path / "new.fmu",
                          lambda b: re.sub(rb'guid="[^"]*"', b'guid="{00000000-0000-0000-0000-000000000000}"', b))
    new_guid.replace(fmu)
    with pytest.raises(SlaveError, match=r"GUID mismatch: the FMU .* now has guid '\{00000000"):
        FMUSlave("G", fmu, description=checked)


def test_an_archive_extracted_again_is_not_inflated_again_until_it_changes(c_fmus, tmp_path, monkeypatch):  # noqa: F811
    """safe_extract keeps the members it inflated: the same file extracts the same bytes without
    inflating them; the file rewritten (other bytes in a member) is inflated again."""
    from cosim.files import safety
    monkeypatch.setattr(safety, "_MEMBERS", {})
    fmu = _with(c_fmus["gain"], tmp_path / "gain.fmu", [("resources/table.txt", b"1 2 3")])
    first = safe_extract(fmu, tmp_path / "a")
    inflated = safety._inflate

    def refused(*a):
        raise AssertionError("inflated again")
    with monkeypatch.context() as m:
        m.setattr(safety, "_inflate", refused)
        second = safe_extract(fmu, tmp_path / "b")
    assert _files(first) == _files(second)
    assert all((first / f).read_bytes() == (second / f).read_bytes() for f in _files(first))
    _with(c_fmus["gain"], tmp_path / "new.fmu", [("resources/table.txt", b"4 5 6")]).replace(fmu)
    calls = []
    monkeypatch.setattr(safety, "_inflate", lambda zf, info: calls.append(info.filename) or inflated(zf, info))
    third = safe_extract(fmu, tmp_path / "c")
    assert (third / "resources/table.txt").read_bytes() == b"4 5 6" and "resources/table.txt" in calls
