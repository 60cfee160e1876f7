"""A check of a LAS/LAZ public header block against the file size, before laspy sees it.

laspy trusts the header: a corrupt "number of VLRs" (say 4294967289) makes it read VLR
after VLR past the end of the file while its memory grows, and a NaN or zero scale turns
every coordinate into NaN. :func:`check_las_header` reads the fixed part of the header
with :mod:`struct` (LAS 1.0-1.4 specification, "Public Header Block") and raises a
:class:`~tin.errors.ReadError` that names the field whose value cannot be right.

Byte offsets of the fields checked (little-endian)::

    0   signature "LASF"            94  header size (u16)
    24  version major, minor (u8)   96  offset to point data (u32)
    100 number of VLRs (u32)        104 point data format (u8; bits 6-7 flag LAZ)
    105 point record length (u16)   107 legacy number of point records (u32)
    131 x, y, z scale (3 x f64)     155 x, y, z offset (3 x f64)
    235 start of first EVLR (u64, 1.4)   243 number of EVLRs (u32, 1.4)
    247 number of point records (u64, 1.4)
"""

from __future__ import annotations

import math
import struct
from pathlib import Path

from tin.errors import ReadError

__all__ = ["check_las_header", "POINT_RECORD_SIZES"]

# Bytes per point record of each point data format (LAS 1.4 R15, tables 7-16).
POINT_RECORD_SIZES = (20, 28, 26, 34, 57, 63, 30, 36, 38, 59, 67)
_HEADER_SIZES = {0: 227, 1: 227, 2: 227, 3: 235, 4: 375}  # minimum per minor version
_VLR_HEADER = 54  # bytes of a VLR header (its payload comes on top)
_EVLR_HEADER = 60
_FORMAT_BITS = 0x3F  # the format id; LASzip sets bit 7 (bit 6 set as well: not compressed)


def check_las_header(path: Path) -> None:
    """Raise :class:`ReadError` if the header of ``path`` cannot describe the file.

    Checked: the signature and version; that the header size, the VLRs (at least 54
    bytes each) and, for LAS 1.4, the EVLRs fit before the point data / end of file; the
    point data format (0-10) and its record length; that an uncompressed file holds the
    points its header counts; and that the x, y, z scales are finite and non-zero and
    the offsets finite. Only the first 375 bytes are read.
    """
    size = path.stat().st_size
    with open(path, "rb") as handle:
        head = handle.read(375)
    if head[:4] != b"LASF":
        raise ReadError(
            path, f"not a readable LAS/LAZ file (it starts with {head[:4]!r}, not b'LASF')"
        )
    if len(head) < 227:
        raise ReadError(path, f"truncated: {size} bytes, shorter than a LAS header (227 bytes)")
    major, minor = head[24], head[25]
    if major != 1 or minor not in _HEADER_SIZES:
        raise ReadError(path, f"LAS version {major}.{minor} is not one tin reads (1.0-1.4)")
    header_size, data_offset, n_vlrs, format_byte, record_length = struct.unpack_from(
        "<HIIBH", head, 94
    )
    if not _HEADER_SIZES[minor] <= header_size <= data_offset:
        raise ReadError(
            path,
            f"header size {header_size} is impossible: LAS 1.{minor} needs at least "
            f"{_HEADER_SIZES[minor]} bytes, and the header says point data starts at byte "
            f"{data_offset}",
        )
    if data_offset > size:
        raise ReadError(
            path, f"offset to point data {data_offset} is past the end of the file ({size} bytes)"
        )
    room = data_offset - header_size
    if n_vlrs * _VLR_HEADER > room:
        raise ReadError(
            path,
            f"number of VLRs {n_vlrs} cannot fit: the header says point data starts at byte "
            f"{data_offset}, leaving {room} bytes for VLRs of at least {_VLR_HEADER} bytes each",
        )
    _check_scales(path, head)
    point_format = _point_format(path, format_byte, record_length)
    evlr_start = _check_evlrs(path, head, minor, size, data_offset)
    count = struct.unpack_from("<Q", head, 247)[0] if minor >= 4 else _legacy_count(head)
    compressed = format_byte & 0xC0 == 0x80  # as laspy decides
    if not compressed and data_offset + count * record_length > evlr_start:
        raise ReadError(
            path,
            f"truncated: the header declares {count:,} points of {record_length} bytes "
            f"(point format {point_format}) from byte {data_offset}, but the "
            f"{'EVLRs start' if evlr_start < size else 'file ends'} at byte {evlr_start}",
        )


def _legacy_count(head: bytes) -> int:
    return int(struct.unpack_from("<I", head, 107)[0])


def _check_scales(path: Path, head: bytes) -> None:
    scales = struct.unpack_from("<3d", head, 131)
    offsets = struct.unpack_from("<3d", head, 155)
    for axis, scale, offset in zip("xyz", scales, offsets, strict=True):
        if not math.isfinite(scale) or scale == 0:
            raise ReadError(
                path, f"{axis} scale {scale!r} is not a usable scale factor (finite, non-zero)"
            )
        if not math.isfinite(offset):
            raise ReadError(path, f"{axis} offset {offset!r} is not a finite number")


def _point_format(path: Path, format_byte: int, record_length: int) -> int:
    """The point data format id (compression bits removed), checked with its record size."""
    point_format = format_byte & _FORMAT_BITS
    if point_format >= len(POINT_RECORD_SIZES):
        raw = f" (byte {format_byte})" if point_format != format_byte else ""
        raise ReadError(
            path,
            f"point data format {point_format}{raw} is not one LAS defines "
            f"(0-{len(POINT_RECORD_SIZES) - 1})",
        )
    needed = POINT_RECORD_SIZES[point_format]
    if record_length < needed:
        raise ReadError(
            path,
            f"point data record length {record_length} is too short: point format "
            f"{point_format} records take at least {needed} bytes",
        )
    return point_format


def _check_evlrs(path: Path, head: bytes, minor: int, size: int, data_offset: int) -> int:
    """Where the EVLRs start (the file size when there are none); raise if they cannot fit."""
    if minor < 4:
        return size
    start, count = struct.unpack_from("<QI", head, 235)
    if count == 0:
        return size
    if not data_offset <= start <= size or count * _EVLR_HEADER > size - start:
        raise ReadError(
            path,
            f"number of EVLRs {count} starting at byte {start} cannot fit: point data "
            f"starts at byte {data_offset} and the file ends at byte {size}",
        )
    return int(start)
