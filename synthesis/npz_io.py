"""Reading the arrays of an ``.npz`` archive from untrusted bytes.

Nothing is allocated or decompressed before its size is known and accepted: the archive's
end record bounds its directory, the directory declares every member's uncompressed size
(their sum must stay within the budget), and each member's ``.npy`` header declares its
array's dtype and shape, which must be an accepted dtype (never an object dtype: nothing
is unpickled) and must account for the member's size exactly. Decompression never yields
more than the declared size, and only stored and deflated members are read. Anything else
is refused with :class:`ArchiveError`.
"""

from __future__ import annotations

import io
import math
import os
import stat
import struct
import tempfile
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

MAX_MEMBERS = 32
"""At most this many members in an archive."""
MAX_DIRECTORY_BYTES = 1 << 16
"""At most this many bytes (64 KiB) of the archive's central directory."""
MAX_HEADER_BYTES = 10_000
"""At most this many bytes in a member's ``.npy`` header (numpy's own default limit)."""

_END = b"PK\x05\x06"
_END_SIZE = 22
_LOCATOR = b"PK\x06\x07"
_END64 = b"PK\x06\x06"
_COMPRESSIONS = (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED)


class UntrustedFileError(ValueError):
    """A file handed to the package is not what it must be, or exceeds its size limit."""


class ArchiveError(UntrustedFileError):
    """The bytes are not an archive of the expected arrays, or exceed the size limits."""


def read_regular_file(path: str | os.PathLike, max_bytes: int) -> bytes:
    """The bytes of the regular file ``path`` (a symlink is followed), read once, at most
    ``max_bytes`` of them.

    Devices, pipes and folders are refused before anything is read (``/dev/zero`` would
    read forever), and so is a file larger than ``max_bytes`` (from its size, then again
    from what the read returns, so a file that grows meanwhile is refused too).

    Raises:
        UntrustedFileError: (a ValueError) for anything but a regular file of at most
            ``max_bytes`` bytes.
        OSError: if the file cannot be opened (missing, no permission).
    """
    path = Path(path)
    if not stat.S_ISREG(path.stat().st_mode):
        raise UntrustedFileError("not a regular file")
    with path.open("rb") as handle:
        size = os.fstat(handle.fileno()).st_size
        if size <= max_bytes:
            raw = handle.read(size + 1)  # one more byte tells whether the file grew
    if size > max_bytes or len(raw) > size:
        raise UntrustedFileError(f"the file is larger than the limit of {max_bytes} bytes")
    return raw


@dataclass(frozen=True)
class Member:
    """What one member must hold.

    Attributes:
        kinds: the accepted numpy dtype kinds (``"f"`` floats, ``"iu"`` integers, ``"b"``
            booleans, ``"U"`` unicode strings).
        ndim: the array's number of dimensions.
    """

    kinds: str
    ndim: int


def _directory_bounds(raw: bytes) -> tuple[int, int]:
    """(entries, size in bytes) of the central directory, from the archive's end record."""
    at = raw.rfind(_END, max(0, len(raw) - _END_SIZE - 0xFFFF))
    if at < 0 or at + _END_SIZE > len(raw):
        raise ArchiveError("no zip end record (not an .npz archive, or truncated)")
    entries, size = struct.unpack_from("<HI", raw, at + 10)
    locator = at - 20
    if locator >= 0 and raw[locator : locator + 4] == _LOCATOR:  # zip64
        (offset,) = struct.unpack_from("<Q", raw, locator + 8)
        if offset + 56 > len(raw) or raw[offset : offset + 4] != _END64:
            raise ArchiveError("broken zip64 end record")
        entries, size = struct.unpack_from("<QQ", raw, offset + 32)
    return entries, size


def _header(member: io.BufferedIOBase, name: str) -> tuple[tuple[int, ...], bool, np.dtype]:
    """Shape, Fortran order and dtype from a member's ``.npy`` header (versions 1 and 2)."""
    try:
        version = np.lib.format.read_magic(member)
        if version == (1, 0):
            return np.lib.format.read_array_header_1_0(member, max_header_size=MAX_HEADER_BYTES)
        if version == (2, 0):
            return np.lib.format.read_array_header_2_0(member, max_header_size=MAX_HEADER_BYTES)
    except Exception as exc:  # numpy's parser raises many kinds on hostile headers
        raise ArchiveError(
            f"member {name!r}: unreadable .npy header ({type(exc).__name__}: {exc})"
        ) from None
    raise ArchiveError(f"member {name!r}: unsupported .npy format version {version}")


def _read_member(
    archive: zipfile.ZipFile, info: zipfile.ZipInfo, key: str, spec: Member
) -> np.ndarray:
    with archive.open(info) as member:
        shape, fortran, dtype = _header(member, info.filename)
        if not isinstance(dtype, np.dtype) or dtype.fields is not None or dtype.shape != ():
            raise ArchiveError(f"field {key!r}: structured or sub-array dtype {dtype}")
        if dtype.kind not in spec.kinds or dtype.hasobject:
            raise ArchiveError(f"field {key!r}: dtype {dtype} is not accepted here")
        if len(shape) != spec.ndim or any(n < 0 for n in shape):
            raise ArchiveError(f"field {key!r}: {shape} is not a {spec.ndim}-dimensional shape")
        count = math.prod(shape)
        size = count * dtype.itemsize
        if member.tell() + size != info.file_size:
            raise ArchiveError(
                f"field {key!r}: its header declares {size} bytes of data, the member holds "
                f"{info.file_size - member.tell()}"
            )
        data = member.read(size)
        if len(data) != size or member.read(1):  # reading to the end checks the CRC
            raise ArchiveError(f"field {key!r}: truncated data")
    array = np.frombuffer(data, dtype=dtype, count=count)
    return array.reshape(shape, order="F" if fortran else "C").copy()


def read_arrays(raw: bytes, members: Mapping[str, Member], max_bytes: int) -> dict[str, np.ndarray]:
    """The arrays of the ``.npz`` archive ``raw``, keyed by member name without ``.npy``.

    Args:
        raw: the archive's bytes.
        members: what each accepted member holds; others are refused, absent ones skipped.
        max_bytes: the budget (bytes) for the archive and, separately, for the declared
            uncompressed sizes of all its members together.

    Raises:
        ArchiveError: naming the problem, for anything but an archive of accepted arrays
            within the budget.
    """
    if len(raw) > max_bytes:
        raise ArchiveError(f"the file holds {len(raw)} bytes, more than the limit {max_bytes}")
    entries, directory = _directory_bounds(raw)
    if entries > MAX_MEMBERS or directory > MAX_DIRECTORY_BYTES:
        raise ArchiveError(
            f"the archive declares {entries} members in {directory} bytes of directory "
            f"(limits {MAX_MEMBERS}, {MAX_DIRECTORY_BYTES})"
        )
    with zipfile.ZipFile(io.BytesIO(raw)) as archive:
        infos = archive.infolist()
        if len(infos) > MAX_MEMBERS:
            raise ArchiveError(f"the archive holds {len(infos)} members (limit {MAX_MEMBERS})")
        names = [info.filename for info in infos]
        unknown = sorted({n for n in names if not n.endswith(".npy") or n[:-4] not in members})
        if unknown:
            raise ArchiveError(f"unexpected members {unknown}")
        if len(set(names)) != len(names):
            raise ArchiveError("the archive holds a member twice")
        declared = sum(info.file_size for info in infos)
        if declared > max_bytes:
            raise ArchiveError(
                f"the members declare {declared} bytes uncompressed, more than the limit "
                f"{max_bytes}"
            )
        for info in infos:
            if info.flag_bits & 0x1:
                raise ArchiveError(f"member {info.filename!r} is encrypted")
            if info.compress_type not in _COMPRESSIONS:
                raise ArchiveError(
                    f"member {info.filename!r}: compression method {info.compress_type} "
                    f"(only stored and deflated members are read)"
                )
        arrays = {}
        for info in infos:
            key = info.filename[:-4]
            arrays[key] = _read_member(archive, info, key, members[key])
        return arrays


def write_arrays(path: Path, arrays: Mapping[str, np.ndarray]) -> Path:
    """Write ``arrays`` as an uncompressed ``.npz`` at ``path`` atomically (a temporary file
    in the same folder, then a rename), without pickles; return ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            np.savez(handle, allow_pickle=False, **arrays)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path
