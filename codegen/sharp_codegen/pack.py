"""Packed weight panels: the companion file of a weight blob (docs/packed_weights.md).

The engine's GEMMs read every weight matrix W [n x k] as panels of
PANEL = 64 columns of W^T (core/sharp/ops/gemm.h PackWeights). Packing them
here, once, at conversion time, lets `Init` copy nothing: the engine points
into this file, which can stay in read-only memory or flash beside the blob.
The file names the blob it was made from (its CRC-32, size and layout hash),
so a mismatched pair is refused (kPackBlobMismatch) instead of running with
another network's panels.
"""
from __future__ import annotations

import struct
import zlib
from typing import Dict, List, Mapping, Tuple

import numpy as np

from . import blob as B
from . import panels as P

MAGIC = b"SHRPPACK"
VERSION = 1
ENDIAN_MARKER = 0x0A0B0C0D
HEADER_SIZE = 128
ENTRY_SIZE = 104
NAME_CAPACITY = 80
PANEL = P.PANEL  # must equal sharp::ops::kGemmPanel (checked at load: kPackPanelMismatch)
ALIGNMENT = 64

_HEADER = struct.Struct("<8sIIIIIIQQQQIIQQ32sQ")
assert _HEADER.size == HEADER_SIZE
_ENTRY = struct.Struct("<80sIIQQ")
assert _ENTRY.size == ENTRY_SIZE


class PackError(ValueError):
    pass


def _align(n: int) -> int:
    return (n + ALIGNMENT - 1) // ALIGNMENT * ALIGNMENT


packed_floats = P.packed_floats
pack_matrix = P.pack_matrix


def matrices(tensors: Mapping[str, np.ndarray]) -> List[Tuple[str, np.ndarray]]:
    """Every tensor of two or more dimensions, as [dims[0] x rest], in blob order.

    These are all the GEMM weights (Linear, Conv1d of width 1, attention
    projections) plus a few small embedding tables the engine does not
    multiply with: packing those too costs a few kB and keeps this tool free of
    model knowledge; the engine looks its matrices up by name."""
    out = []
    for name, t in tensors.items():
        if t.ndim >= 2:
            out.append((name, np.asarray(t, dtype="<f4").reshape(t.shape[0], -1)))
    return out


def write_pack(blob_bytes: bytes, producer: str = "sharp-pack 1") -> bytes:
    """The companion file of `blob_bytes` (a valid plain blob: read_blob checks it)."""
    _, tensors, header = B.read_blob(blob_bytes)
    if header["panel"]:
        raise PackError("the blob is the single-file panel form: it holds its panels, it needs no companion")
    mats = matrices(tensors)
    table_off = HEADER_SIZE
    data_off = _align(table_off + ENTRY_SIZE * len(mats))
    table = bytearray()
    chunks = []
    off = data_off
    for name, w in mats:
        raw = name.encode()
        if len(raw) >= NAME_CAPACITY:
            raise PackError(f"tensor name too long: {name}")
        n, k = w.shape
        nbytes = 4 * packed_floats(n, k)
        table += _ENTRY.pack(raw, n, k, off, nbytes)
        chunks.append(pack_matrix(w).tobytes())
        assert len(chunks[-1]) == nbytes and off % ALIGNMENT == 0
        off += nbytes  # a multiple of 64 * 4 bytes: the next panel set stays aligned
    data_size = off - data_off
    file_size = data_off + data_size + 4
    prod = producer.encode()[:31]
    head = _HEADER.pack(MAGIC, VERSION, ENDIAN_MARKER, HEADER_SIZE, PANEL, len(mats), ENTRY_SIZE,
                        table_off, data_off, data_size, file_size, header["crc32"], 0,
                        header["file_size"], header["layout_hash"], prod + b"\0" * (32 - len(prod)), 0)
    body = head + bytes(table) + b"\0" * (data_off - table_off - len(table)) + b"".join(chunks)
    assert len(body) == file_size - 4
    return body + struct.pack("<I", zlib.crc32(body) & 0xFFFFFFFF)


def write_single_file(blob_bytes: bytes, producer: str = "sharp-pack 1") -> bytes:
    """The single-file panel form of `blob_bytes` (a valid plain blob): the same
    tensors, the GEMM weights as panels (docs/blob_format.md, "The panel form")."""
    config, tensors, header = B.read_blob(blob_bytes)
    if header["panel"]:
        raise PackError("the blob is already the single-file panel form")
    return B.write_blob(tensors, config, producer, panel=PANEL)


def read_pack(data: bytes) -> Tuple[Dict[str, object], Dict[str, np.ndarray]]:
    """Parse and check a companion file: (header fields, {name: packed floats})."""
    if len(data) < HEADER_SIZE:
        raise PackError("truncated")
    (magic, version, marker, header_size, panel, count, entry_size, table_off, data_off, data_size,
     file_size, blob_crc, _, blob_size, layout_hash, producer, _) = _HEADER.unpack_from(data, 0)
    if magic != MAGIC:
        raise PackError("bad magic")
    if marker != ENDIAN_MARKER or version != VERSION or header_size != HEADER_SIZE or entry_size != ENTRY_SIZE:
        raise PackError("bad header")
    if len(data) != file_size or zlib.crc32(data[:file_size - 4]) & 0xFFFFFFFF != \
            struct.unpack_from("<I", data, file_size - 4)[0]:
        raise PackError("size or CRC mismatch")
    out = {}
    for i in range(count):
        name, n, k, off, nbytes = _ENTRY.unpack_from(data, table_off + i * ENTRY_SIZE)
        out[name.split(b"\0", 1)[0].decode()] = np.frombuffer(data, dtype="<f4", count=nbytes // 4, offset=off)
    fields = {"panel": panel, "blob_crc32": blob_crc, "blob_file_size": blob_size, "blob_layout_hash": layout_hash,
              "data_offset": data_off, "data_size": data_size, "file_size": file_size,
              "producer": producer.split(b"\0", 1)[0].decode()}
    return fields, out
