"""Hostile library files, crafted: ``.npy`` members with chosen headers, zip archives with
chosen members, compression, flags and declared sizes.

The inputs of the untrusted-file tests (``tests/synthesis/test_library_files.py``,
``tests/test_properties.py``) and of ``basket-throw fuzz`` (:mod:`baselines.cli.fuzzing`);
nothing else uses it.
"""

from __future__ import annotations

import io
import struct
import warnings
import zipfile

import numpy as np

__all__ = [
    "MAGIC",
    "archive",
    "arrays",
    "deflate_bomb",
    "flip_data_byte",
    "header",
    "members",
    "npy",
    "npy_with_header",
    "patch_directory",
    "with_arrays",
]

MAGIC = b"\x93NUMPY"


def npy(array: np.ndarray) -> bytes:
    """The ``.npy`` bytes numpy writes for ``array`` (pickles allowed, for object arrays)."""
    out = io.BytesIO()
    np.save(out, array, allow_pickle=True)
    return out.getvalue()


def npy_with_header(header: str | bytes, data: bytes = b"", version: int = 1) -> bytes:
    """A ``.npy`` member with a verbatim header (padded and newline-terminated) and data."""
    body = header.encode("latin1") if isinstance(header, str) else header
    length_format = "<H" if version == 1 else "<I"
    prefix = len(MAGIC) + 2 + struct.calcsize(length_format)
    body += b" " * (-(prefix + len(body) + 1) % 64) + b"\n"
    return MAGIC + bytes([version, 0]) + struct.pack(length_format, len(body)) + body + data


def header(descr: str = "<f8", shape: tuple = (3,), fortran: bool = False) -> str:
    """A well-formed header dictionary, as text."""
    return f"{{'descr': {descr!r}, 'fortran_order': {fortran}, 'shape': {shape}, }}"


def archive(
    members: dict[str, bytes], compression: int = zipfile.ZIP_STORED, duplicate: str = ""
) -> bytes:
    """A zip archive of ``members`` (name without ``.npy`` -> bytes); ``duplicate`` names a
    member written twice."""
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", compression=compression) as zf:
        for name, data in members.items():
            zf.writestr(f"{name}.npy", data)
        if duplicate:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # zipfile warns of the duplicate name
                zf.writestr(f"{duplicate}.npy", members[duplicate])
    return out.getvalue()


def members(raw: bytes) -> dict[str, bytes]:
    """The members (name without ``.npy`` -> bytes) of a well-formed archive."""
    with zipfile.ZipFile(io.BytesIO(raw)) as zf:
        return {info.filename[:-4]: zf.read(info) for info in zf.infolist()}


def arrays(raw: bytes) -> dict[str, np.ndarray]:
    """The arrays of a well-formed library file."""
    with np.load(io.BytesIO(raw), allow_pickle=False) as data:
        return {key: data[key] for key in data.files}


def with_arrays(raw: bytes, **changes: np.ndarray) -> bytes:
    """A library file ``raw`` with some arrays replaced (written by numpy)."""
    parts = members(raw)
    parts.update({key: npy(value) for key, value in changes.items()})
    return archive(parts)


def patch_directory(raw: bytes, name: str | None, **fields: int) -> bytes:
    """``raw`` with fields of member ``name``'s central-directory entry and local header
    (``None``: of every member) overwritten: ``flag_bits``, ``compress_type``,
    ``file_size`` (uncompressed)."""
    data = bytearray(raw)
    encoded = f"{name}.npy".encode()
    central = {"flag_bits": (8, "<H"), "compress_type": (10, "<H"), "file_size": (24, "<I")}
    local = {"flag_bits": (6, "<H"), "compress_type": (8, "<H"), "file_size": (22, "<I")}
    for signature, offsets, name_at in ((b"PK\x01\x02", central, 46), (b"PK\x03\x04", local, 30)):
        at = data.find(signature)
        while at >= 0:
            if name is None or data[at + name_at : at + name_at + len(encoded)] == encoded:
                for key, value in fields.items():
                    offset, fmt = offsets[key]
                    struct.pack_into(fmt, data, at + offset, value)
            at = data.find(signature, at + 4)
    return bytes(data)


def flip_data_byte(raw: bytes, name: str) -> bytes:
    """``raw`` with one bit flipped in the middle of member ``name``'s stored data (its CRC
    then fails)."""
    with zipfile.ZipFile(io.BytesIO(raw)) as zf:
        info = zf.getinfo(f"{name}.npy")
    name_length, extra_length = struct.unpack_from("<HH", raw, info.header_offset + 26)
    at = info.header_offset + 30 + name_length + extra_length + info.compress_size // 2
    return raw[:at] + bytes([raw[at] ^ 1]) + raw[at + 1 :]


def deflate_bomb(name: str, size: int) -> bytes:
    """An archive whose one deflated member ``name`` declares (and holds) a float64 array of
    ``size`` bytes of zeros: about a thousandth of that on disk."""
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED, compresslevel=9) as zf:
        with zf.open(f"{name}.npy", "w", force_zip64=False) as member:
            member.write(npy_with_header(header("<f8", (size // 8,))))
            block = bytes(1 << 20)
            for _ in range(size // len(block)):
                member.write(block)
    return out.getvalue()
