"""Hostile input: checked archive extraction and screened XML parsing.

FMUs and SSP archives come from strangers. Everything the master opens goes through here first:

* :func:`check_archive` / :func:`safe_extract` / :func:`read_member`: a zip archive is listed and
  checked, every member (also when only some are extracted), before anything is written: no
  absolute paths, drive letters, backslashes, ``..`` parts, NUL characters or duplicate names; no
  symbolic links or other special files; no encrypted members; no compression method zipfile
  cannot read (stored, deflate, bzip2 and LZMA only); no member more than :data:`MAX_DEPTH`
  folders deep; at most :data:`MAX_MEMBERS` members and :data:`MAX_ARCHIVE_BYTES` uncompressed
  bytes in all (counted while extracting too, so headers that lie do not help). A truncated or
  corrupt archive (no central directory, bad CRC, short data) is refused with a clear message.
* :func:`check_extraction_budget`: the archives a run extracts (its ``.ssp``, and one FMU per
  component, so an FMU named by three components counts three times) add up to at most
  :data:`MAX_ARCHIVE_BYTES` per run.
* :func:`refuse_special`: a path that is a FIFO, a socket or a device (``/dev/zero``) is refused
  before anything opens it (reading one hangs or never ends); :func:`check_archive` and
  :func:`parse_xml` call it on the paths they are given.
* :func:`screen_xml` / :func:`parse_xml`: an XML document (``modelDescription.xml``, ``.ssd``,
  ``.ssv``) is refused if it declares a DOCTYPE or an ENTITY (an FMI or SSP file has no use for a
  DTD, and FMPy parses with lxml's default parser, which expands internal entities), is larger
  than :data:`MAX_XML_BYTES`, and is then parsed by a parser that loads no DTD, resolves no
  entities and reads nothing from the network.

Every refusal is an :class:`UnsafeInputError` (a :class:`cosim.errors.CosimError`, defined in
:mod:`cosim.errors` and re-exported here).
"""
from __future__ import annotations

import os
import stat
import zipfile
import zlib
from pathlib import Path

from ..errors import UnsafeInputError

__all__ = ["UnsafeInputError", "MAX_ARCHIVE_BYTES", "MAX_MEMBERS", "MAX_DEPTH", "MAX_XML_BYTES", "refuse_special",
           "check_archive", "check_extraction_budget", "wanted", "safe_extract", "read_member", "screen_xml",
           "parse_xml", "xml_parser"]

#: total uncompressed size of an archive that is extracted (bytes); override with COSIM_MAX_ARCHIVE_BYTES
MAX_ARCHIVE_BYTES = int(os.environ.get("COSIM_MAX_ARCHIVE_BYTES", str(4 * 1024 ** 3)))
#: number of members of an archive
MAX_MEMBERS = int(os.environ.get("COSIM_MAX_ARCHIVE_MEMBERS", "100000"))
#: folders above a member of an archive (``a/b/c.txt``: 2); override with COSIM_MAX_ARCHIVE_DEPTH
MAX_DEPTH = int(os.environ.get("COSIM_MAX_ARCHIVE_DEPTH", "64"))
#: the compression methods zipfile reads (stored, deflate, bzip2, LZMA)
_METHODS = {zipfile.ZIP_STORED: "stored", zipfile.ZIP_DEFLATED: "deflate", zipfile.ZIP_BZIP2: "bzip2",
            zipfile.ZIP_LZMA: "LZMA"}
#: size of one XML document (bytes)
MAX_XML_BYTES = int(os.environ.get("COSIM_MAX_XML_BYTES", str(512 * 1024 ** 2)))

_CHUNK = 1 << 20


_SPECIAL = ((stat.S_ISFIFO, "a FIFO (named pipe)"), (stat.S_ISSOCK, "a socket"),
            (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"))


def refuse_special(path: str | os.PathLike, what: str = "") -> None:
    """Raise UnsafeInputError if ``path`` (links followed) exists and is neither a regular file nor a
    folder: a FIFO, socket or device is never opened. ``what`` names the use (``"an FMU"``); a missing
    path is left to the caller's own message."""
    try:
        mode = os.stat(path).st_mode
    except (OSError, ValueError):
        return
    if stat.S_ISREG(mode) or stat.S_ISDIR(mode):
        return
    kind = next((text for test, text in _SPECIAL if test(mode)), f"a special file (mode {stat.S_IFMT(mode):o})")
    raise UnsafeInputError(f"{path} is {kind}, not a regular file; refused{' as ' + what if what else ''} "
                           f"before reading it (only regular files and folders are read)")


# ---- archives ----------------------------------------------------------------------------------------

def _corrupt(archive, e: Exception) -> UnsafeInputError:
    return UnsafeInputError(f"{archive}: not a valid zip archive (truncated or corrupt: {e})")


def _parts(name: str) -> list[str]:
    """The folders and file of the relative member name ``name`` (``PurePosixPath(name).parts``:
    empty and ``.`` parts dropped)."""
    return [p for p in name.split("/") if p and p != "."]


def _check_name(archive, name: str) -> None:
    bad = None
    if not name:
        bad = "an empty name"
    elif "\x00" in name:
        bad = "a NUL character"
    elif name.startswith(("/", "\\")):
        bad = "an absolute path"
    elif "\\" in name:
        bad = "a backslash"
    elif ":" in name:
        bad = "a drive letter or ':'"
    elif ".." in name.split("/"):
        bad = "a '..' part (it leaves the extraction folder)"
    elif name.count("/") > MAX_DEPTH and len(_parts(name)) - 1 > MAX_DEPTH:
        bad = (f"{len(_parts(name)) - 1} folders above it, more than the limit of {MAX_DEPTH} "
               f"(set COSIM_MAX_ARCHIVE_DEPTH to raise it)")
    if bad:
        shown = name if len(name) <= 80 else name[:60] + "..." + name[-16:]
        raise UnsafeInputError(f"{archive}: member {shown!r} has {bad}; refused (archives must hold relative "
                               f"paths inside the archive only)")


def check_archive(archive: str | os.PathLike, *, max_total: int | None = None,
                  max_members: int | None = None) -> list[zipfile.ZipInfo]:
    """List and check a zip archive (see the module docstring); returns its members.

    Raises UnsafeInputError for an unsafe, oversized, truncated or corrupt archive.
    """
    with _open_archive(archive) as zf:
        return _checked_members(archive, zf.infolist(), max_total, max_members)


def _open_archive(archive: str | os.PathLike) -> zipfile.ZipFile:
    """The zip archive opened (its central directory read), or UnsafeInputError."""
    refuse_special(archive, "an archive")
    try:
        return zipfile.ZipFile(archive)
    except (zipfile.BadZipFile, zipfile.LargeZipFile, EOFError, ValueError, zlib.error) as e:
        raise _corrupt(archive, e) from None
    except OSError as e:
        raise UnsafeInputError(f"{archive}: cannot read the archive: {e}") from None


def _checked_members(archive, infos: list[zipfile.ZipInfo], max_total: int | None,
                     max_members: int | None) -> list[zipfile.ZipInfo]:
    """:func:`check_archive`'s checks of the members ``infos`` of ``archive``; returns them."""
    max_total = MAX_ARCHIVE_BYTES if max_total is None else max_total
    max_members = MAX_MEMBERS if max_members is None else max_members
    if len(infos) > max_members:
        raise UnsafeInputError(f"{archive}: {len(infos)} members, more than the limit of {max_members}")
    seen: set[str] = set()
    total = 0
    for info in infos:
        name = info.filename
        _check_name(archive, name)
        key = name.rstrip("/")
        if key in seen:
            raise UnsafeInputError(f"{archive}: member {name!r} appears twice; refused")
        seen.add(key)
        mode = (info.external_attr >> 16) & 0o170000
        if mode == stat.S_IFLNK:
            raise UnsafeInputError(f"{archive}: member {name!r} is a symbolic link; links are refused")
        if mode not in (0, stat.S_IFREG, stat.S_IFDIR):
            raise UnsafeInputError(f"{archive}: member {name!r} is not a regular file or folder (mode {mode:o}); "
                                   f"refused")
        if info.flag_bits & 0x1:
            raise UnsafeInputError(f"{archive}: member {name!r} is encrypted; refused")
        if info.compress_type not in _METHODS:
            raise UnsafeInputError(f"{archive}: member {name!r} is compressed with method {info.compress_type}, "
                                   f"which cannot be read (only {', '.join(_METHODS.values())}); refused")
        total += info.file_size
        if total > max_total:
            raise UnsafeInputError(f"{archive}: the members add up to more than {max_total} bytes uncompressed "
                                   f"(limit; set COSIM_MAX_ARCHIVE_BYTES to raise it)")
    return infos


def check_extraction_budget(archives, max_total: int | None = None) -> int:
    """The uncompressed bytes a run extracts: ``archives`` is ``(component, path)`` of each
    component's FMU (a folder or a missing file counts nothing; component None: the system's own
    ``.ssp``); each component extracts its own copy, so an archive named by N components counts N
    times. UnsafeInputError naming the components when the sum is over ``max_total``
    (:data:`MAX_ARCHIVE_BYTES`: the budget is per run, not per archive); returns the sum."""
    max_total = MAX_ARCHIVE_BYTES if max_total is None else max_total
    total, names = 0, []
    for name, path in archives:
        if not os.path.isfile(path) or not zipfile.is_zipfile(path):
            continue
        total += sum(i.file_size for i in check_archive(path, max_total=max_total))
        names.append(name if name is not None else f"the system archive {Path(path).name}")
        if total > max_total:
            raise UnsafeInputError(f"the archives this run extracts ({', '.join(names)}) add up to more than "
                                   f"{max_total} bytes uncompressed (each component extracts its own copy of its "
                                   f"FMU; the limit is per run; set COSIM_MAX_ARCHIVE_BYTES to raise it)",
                                   name)
    return total


def wanted(name: str, only: tuple[str, ...] | None) -> bool:
    """Whether the member ``name`` is one of ``only``: a name that ends in ``/`` stands for a
    folder and everything below it, any other for that member alone (None: every member)."""
    if only is None:
        return True
    return any(name.startswith(o) if o.endswith("/") else name == o for o in only)


def safe_extract(archive: str | os.PathLike, target: str | os.PathLike, *, max_total: int | None = None,
                 max_members: int | None = None, only: tuple[str, ...] | None = None) -> Path:
    """Extract a zip archive into the folder ``target`` after :func:`check_archive`; returns ``target``.

    The whole archive is checked, every member; with ``only`` (member names, ``"folder/"`` for a
    folder and what is below it: :func:`wanted`) just those members are written, e.g. what loading
    an FMU needs, not its ``sources/`` or ``documentation/``. Files are created exclusively (never
    through an existing link), the bytes written are counted against ``max_total``, and every
    written member's CRC is checked. On any failure the partial extraction is left for the caller
    to remove and UnsafeInputError is raised.
    """
    max_total = MAX_ARCHIVE_BYTES if max_total is None else max_total
    zf = _open_archive(archive)           # once: the members checked are the members extracted
    try:
        infos = [i for i in _checked_members(archive, zf.infolist(), max_total, max_members)
                 if wanted(i.filename, only)]
        os.makedirs(target, exist_ok=True)
        root = os.path.realpath(target)
    except BaseException:
        zf.close()
        raise
    inside = root if root.endswith(os.sep) else root + os.sep
    folders = {root}        # the folders made and found inside ``root`` (links resolved) in this extraction
    written = 0
    try:
        with zf:
            st = os.fstat(zf.fp.fileno())     # the file being read, whatever its path names now
            archive_id = (st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns)
            for info in infos:
                dest = os.path.join(root, *_parts(info.filename))
                if dest != root and not dest.startswith(inside):
                    raise UnsafeInputError(f"{archive}: member {info.filename!r} leaves the extraction folder")
                if info.is_dir():
                    os.makedirs(dest, exist_ok=True)
                    continue
                parent = os.path.dirname(dest)
                if parent not in folders:
                    os.makedirs(parent, exist_ok=True)
                    real = os.path.realpath(parent)
                    if real != root and not real.startswith(inside):
                        raise UnsafeInputError(f"{archive}: member {info.filename!r} leaves the extraction folder")
                    folders.add(parent)
                fd = os.open(dest, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0), 0o644)
                key = (archive_id, info.filename, info.CRC, info.file_size, info.compress_size, info.header_offset)
                known = _MEMBERS.get(key)
                with os.fdopen(fd, "wb") as out:
                    fresh = known is None or zlib.crc32(known) != info.CRC
                    # inflated before, from this very file (its CRC checked again), or now
                    chunks = _inflate(zf, info) if fresh else [known]
                    kept = []
                    for chunk in chunks:
                        written += len(chunk)
                        if written > max_total:
                            raise UnsafeInputError(f"{archive}: more than {max_total} bytes when extracted "
                                                   f"(limit; set COSIM_MAX_ARCHIVE_BYTES to raise it)")
                        out.write(chunk)
                        if info.file_size <= _MEMBER_CACHE_BYTES // 8:
                            kept.append(chunk)
                    if kept and fresh:          # read to its end: zipfile checked its CRC
                        _remember(key, b"".join(kept))
    except UnsafeInputError:
        raise
    except (zipfile.BadZipFile, EOFError, zlib.error, ValueError) as e:
        raise _corrupt(archive, e) from None
    except OSError as e:
        raise UnsafeInputError(f"{archive}: extraction failed: {e}") from None
    return Path(root)


#: [bytes] the most :func:`safe_extract` keeps of the members it inflated (one process)
_MEMBER_CACHE_BYTES = 64 * 1024 ** 2
#: the members inflated by :func:`safe_extract`, keyed by the archive file (device, inode, size,
#: modification and change times [ns]) and the member's central-directory entry (name, CRC, sizes,
#: offset): an FMU loaded again (one instance per component and run) is not inflated again; the
#: kept bytes are written only when their CRC is the entry's
_MEMBERS: dict[tuple, bytes] = {}


def _inflate(zf: zipfile.ZipFile, info: zipfile.ZipInfo):
    """The member's bytes, chunk by chunk (zipfile checks the CRC at the end)."""
    with zf.open(info) as src:
        while True:
            chunk = src.read(_CHUNK)
            if not chunk:
                return
            yield chunk


def _remember(key: tuple, data: bytes) -> None:
    if sum(map(len, _MEMBERS.values())) + len(data) > _MEMBER_CACHE_BYTES:
        _MEMBERS.clear()
    _MEMBERS[key] = data


def read_member(archive: str | os.PathLike, name: str, *, max_bytes: int | None = None,
                infos: list[zipfile.ZipInfo] | None = None) -> bytes | None:
    """The bytes of one member of a checked archive (None if absent), at most ``max_bytes``."""
    max_bytes = MAX_XML_BYTES if max_bytes is None else max_bytes
    if infos is None:
        infos = check_archive(archive)
    info = next((i for i in infos if i.filename == name), None)
    if info is None:
        return None
    if info.file_size > max_bytes:
        raise UnsafeInputError(f"{archive}: {name} is {info.file_size} bytes, more than the limit of {max_bytes}")
    try:
        with zipfile.ZipFile(archive) as zf, zf.open(info) as f:
            data = f.read(max_bytes + 1)
    except (zipfile.BadZipFile, EOFError, zlib.error, ValueError) as e:
        raise _corrupt(archive, e) from None
    except OSError as e:
        raise UnsafeInputError(f"{archive}: cannot read {name}: {e}") from None
    if len(data) > max_bytes:
        raise UnsafeInputError(f"{archive}: {name} is more than {max_bytes} bytes")
    return data


# ---- XML -----------------------------------------------------------------------------------------------

_BOMS = ((b"\x00\x00\xfe\xff", "utf-32-be"), (b"\xff\xfe\x00\x00", "utf-32-le"),
         (b"\xfe\xff", "utf-16-be"), (b"\xff\xfe", "utf-16-le"))


def _as_text(data: bytes) -> str:
    """Decode enough to search for declarations, whatever the (BOM-marked or NUL-padded) encoding."""
    for bom, enc in _BOMS:
        if data.startswith(bom):
            return data.decode(enc, "replace")
    head = data[:4]
    if head == b"\x00\x00\x00<":
        return data.decode("utf-32-be", "replace")
    if head == b"<\x00\x00\x00":
        return data.decode("utf-32-le", "replace")
    if head[:2] == b"\x00<":
        return data.decode("utf-16-be", "replace")
    if head[:2] == b"<\x00":
        return data.decode("utf-16-le", "replace")
    return data.decode("latin-1")           # ASCII-compatible encodings: the markup is ASCII


def screen_xml(data: bytes, where: str) -> None:
    """Refuse an XML document that is too large or declares a DOCTYPE or ENTITY."""
    if len(data) > MAX_XML_BYTES:
        raise UnsafeInputError(f"{where}: {len(data)} bytes of XML, more than the limit of {MAX_XML_BYTES}")
    text = _as_text(data)
    for decl in ("<!DOCTYPE", "<!ENTITY"):
        if decl in text:
            raise UnsafeInputError(f"{where}: the XML declares {decl[2:]}; DTDs and entity declarations are "
                                   f"refused (no FMI or SSP file needs them; they allow entity-expansion and "
                                   f"external-entity attacks)")


def xml_parser():
    """An lxml parser that loads no DTD, resolves no entities and reads nothing from the network."""
    from lxml import etree
    return etree.XMLParser(resolve_entities=False, load_dtd=False, dtd_validation=False, no_network=True,
                           huge_tree=False, remove_blank_text=False)


def parse_xml(source: bytes | str | os.PathLike, where: str | None = None):
    """Screen (:func:`screen_xml`) and parse an XML document (bytes or a file path); returns the root
    element. Raises UnsafeInputError for a refused document and ``lxml.etree.XMLSyntaxError`` for one
    that is not well formed."""
    from lxml import etree
    if isinstance(source, (bytes, bytearray)):
        data = bytes(source)
        where = where or "XML document"
    else:
        p = Path(source)
        where = where or str(p)
        refuse_special(p, "an XML document")
        try:
            size = p.stat().st_size
            if size > MAX_XML_BYTES:
                raise UnsafeInputError(f"{where}: {size} bytes of XML, more than the limit of {MAX_XML_BYTES}")
            data = p.read_bytes()
        except OSError as e:
            raise UnsafeInputError(f"{where}: cannot read: {e}") from None
    screen_xml(data, where)
    root = etree.fromstring(data, xml_parser())
    info = root.getroottree().docinfo
    if info.internalDTD is not None or info.doctype:
        raise UnsafeInputError(f"{where}: the XML has a DOCTYPE; refused")
    return root
