"""Write and read SHARP weight blobs (format: docs/blob_format.md).

The writer takes already-converted float32 tensors keyed by their layout
name; `convert.py` is what turns a checkpoint into those. With `panel` it
writes the single-file panel form (the GEMM weights as the panels the engine
reads, docs/blob_format.md "The panel form"). The reader is used by tests and
tools, reads both forms (it gives the panel form's matrices back unpacked,
bit for bit) and checks the same things as the C++ loader except the
comparison with a compiled configuration.
"""
from __future__ import annotations

import struct
import zlib
from typing import Dict, List, Mapping, Tuple

import numpy as np

from . import layout as L
from . import panels as P

_HEADER = struct.Struct("<8sIIIIIIQQQQQQQ32s8s")
assert _HEADER.size == L.HEADER_SIZE
_TENSOR = struct.Struct("<80sII4IQQQ")
assert _TENSOR.size == L.TENSOR_ENTRY_SIZE


class BlobError(ValueError):
    pass


def _align(n: int) -> int:
    return (n + L.ALIGNMENT - 1) // L.ALIGNMENT * L.ALIGNMENT


def _pad_str(s: str, n: int) -> bytes:
    b = s.encode()
    if len(b) >= n:
        raise BlobError(f"string too long for {n} bytes: {s!r}")
    return b + b"\0" * (n - len(b))


def encode_config(config: Mapping[str, object]) -> bytes:
    out = bytearray()
    for key in L.CONFIG_KEYS:
        value = config[key.name]
        entry = _pad_str(key.name, L.CONFIG_KEY_CAPACITY) + struct.pack("<II", key.type, 0)
        if key.type == L.TYPE_INT:
            entry += struct.pack("<q", int(value)) + b"\0" * 16
        elif key.type == L.TYPE_FLOAT:
            entry += struct.pack("<d", float(value)) + b"\0" * 16
        else:
            entry += _pad_str(str(value), L.CONFIG_VALUE_CAPACITY)
        assert len(entry) == L.CONFIG_ENTRY_SIZE
        out += entry
    return bytes(out)


def _stored(name: str, arr: np.ndarray, gemm: frozenset) -> Tuple[int, bytes]:
    """(dtype, bytes) of a tensor: a GEMM weight as panels in the panel form."""
    if name in gemm:
        return L.DTYPE_F32_PANELS, P.pack_matrix(arr.reshape(arr.shape[0], -1)).tobytes()
    return L.DTYPE_F32, arr.tobytes()


def write_blob(tensors: Mapping[str, np.ndarray], config: Mapping[str, object],
               producer: str = "sharp-convert 1", panel: int = 0) -> bytes:
    """Serialise `tensors` (exactly the layout's tensors for `config`);
    panel = layout.PANEL_WIDTH: the single-file panel form."""
    if panel not in (0, P.PANEL):
        raise BlobError(f"panel width {panel}: this layout packs {P.PANEL}")
    gemm = L.gemm_names() if panel else frozenset()
    table = L.resolved_table(config)
    expected = [n for n, _ in table]
    if set(tensors) != set(expected):
        missing = sorted(set(expected) - set(tensors))
        extra = sorted(set(tensors) - set(expected))
        raise BlobError(f"tensor set differs from layout: missing {missing[:5]}, extra {extra[:5]}")
    config_bytes = encode_config(config)
    table_offset = L.HEADER_SIZE + len(config_bytes)
    data_offset = _align(table_offset + L.TENSOR_ENTRY_SIZE * len(table))

    entries = bytearray()
    data = bytearray()
    for name, shape in table:
        arr = np.asarray(tensors[name], dtype="<f4")
        arr = arr.copy(order="C") if not arr.flags.c_contiguous else arr
        if tuple(arr.shape) != tuple(shape):
            raise BlobError(f"{name}: shape {arr.shape} != layout {shape}")
        offset = data_offset + len(data)
        dtype, raw = _stored(name, arr, gemm)
        dims = list(shape) + [0] * (L.MAX_DIMS - len(shape))
        entries += _TENSOR.pack(_pad_str(name, L.TENSOR_NAME_CAPACITY), dtype, len(shape),
                                *dims, offset, len(raw), 0)
        data += raw
        data += b"\0" * (_align(len(data)) - len(data))
    file_size = data_offset + len(data) + 4
    header = _HEADER.pack(
        L.PANEL_MAGIC if panel else L.MAGIC, L.FORMAT_VERSION, L.ENDIAN_MARKER, L.HEADER_SIZE, L.ALIGNMENT,
        len(L.CONFIG_KEYS), len(table), L.HEADER_SIZE, table_offset, data_offset, len(data),
        file_size, L.fnv1a64(config_bytes), L.fnv1a64(L.layout_signature(config, panel=panel)),
        _pad_str(producer, 32), struct.pack("<II", panel, 0))
    body = header + config_bytes + bytes(entries)
    body += b"\0" * (data_offset - len(body)) + bytes(data)
    return body + struct.pack("<I", zlib.crc32(body) & 0xFFFFFFFF)


def read_blob(blob: bytes) -> Tuple[Dict[str, object], Dict[str, np.ndarray], Dict[str, object]]:
    """Parse and validate a blob: returns (config, tensors, header fields)."""
    if len(blob) < L.HEADER_SIZE:
        raise BlobError("truncated: shorter than the header")
    (magic, version, marker, header_size, alignment, n_cfg, n_tensors, cfg_off, table_off,
     data_off, data_size, file_size, cfg_hash, layout_hash, producer, reserved) = _HEADER.unpack_from(blob, 0)
    if magic not in (L.MAGIC, L.PANEL_MAGIC):
        raise BlobError("bad magic")
    panel, reserved_rest = struct.unpack("<II", reserved)
    if (magic == L.MAGIC and panel != 0) or (magic == L.PANEL_MAGIC and panel == 0) or reserved_rest:
        raise BlobError("bad header: reserved bytes / panel width")
    if marker != L.ENDIAN_MARKER:
        raise BlobError("wrong endianness" if marker == 0x0D0C0B0A else "bad endian marker")
    if header_size != L.HEADER_SIZE or alignment != L.ALIGNMENT:
        raise BlobError("bad header")
    if version != L.FORMAT_VERSION:
        raise BlobError(f"unsupported version {version}")
    if len(blob) < file_size:
        raise BlobError("truncated")
    if len(blob) > file_size:
        raise BlobError(f"{len(blob) - file_size} trailing byte(s) after file_size {file_size}")
    crc = struct.unpack_from("<I", blob, file_size - 4)[0]
    if zlib.crc32(blob[:file_size - 4]) & 0xFFFFFFFF != crc:
        raise BlobError("CRC mismatch")
    if panel not in (0, P.PANEL):
        raise BlobError(f"panel form of width {panel}: this layout reads {P.PANEL}")
    cfg_bytes = blob[cfg_off:cfg_off + n_cfg * L.CONFIG_ENTRY_SIZE]
    if L.fnv1a64(cfg_bytes) != cfg_hash:
        raise BlobError("config hash mismatch")
    config: Dict[str, object] = {}
    for i in range(n_cfg):
        e = cfg_bytes[i * L.CONFIG_ENTRY_SIZE:(i + 1) * L.CONFIG_ENTRY_SIZE]
        key = e[:L.CONFIG_KEY_CAPACITY].split(b"\0", 1)[0].decode()
        typ = struct.unpack_from("<I", e, 32)[0]
        if typ == L.TYPE_INT:
            config[key] = struct.unpack_from("<q", e, 40)[0]
        elif typ == L.TYPE_FLOAT:
            config[key] = struct.unpack_from("<d", e, 40)[0]
        elif typ == L.TYPE_STRING:
            config[key] = e[40:].split(b"\0", 1)[0].decode()
        else:
            raise BlobError(f"config key {key}: bad type {typ}")
    tensors: Dict[str, np.ndarray] = {}
    gemm = L.gemm_names() if panel else frozenset()
    prev_end = data_off
    for i in range(n_tensors):
        (name, dtype, ndim, d0, d1, d2, d3, off, nbytes, _) = _TENSOR.unpack_from(
            blob, table_off + i * L.TENSOR_ENTRY_SIZE)
        name = name.split(b"\0", 1)[0].decode()
        shape = (d0, d1, d2, d3)[:ndim]
        numel = int(np.prod(shape, dtype=np.int64))
        want = (L.DTYPE_F32_PANELS, 4 * P.packed_floats(shape[0], numel // shape[0])) if ndim >= 2 and name in gemm \
            else (L.DTYPE_F32, 4 * numel)
        if (dtype, nbytes) != want:
            raise BlobError(f"{name}: bad entry")
        if off % L.ALIGNMENT or off < prev_end or off + nbytes > file_size - 4:
            raise BlobError(f"{name}: bad offset")
        prev_end = off + nbytes
        if name in tensors:
            raise BlobError(f"duplicate tensor {name}")
        flat = np.frombuffer(blob, dtype="<f4", count=nbytes // 4, offset=off)
        if dtype == L.DTYPE_F32_PANELS:
            flat = P.unpack_matrix(flat, shape[0], numel // shape[0])
        tensors[name] = flat.reshape(shape)
    if layout_hash != L.fnv1a64(L.layout_signature(config, panel=panel)):
        raise BlobError("layout hash does not match the config's layout")
    header = {"version": version, "file_size": file_size, "data_offset": data_off,
              "producer": producer.split(b"\0", 1)[0].decode(), "crc32": crc,
              "config_hash": cfg_hash, "layout_hash": layout_hash, "panel": panel}
    return config, tensors, header


def emit_cpp_array(blob: bytes, symbol: str, source_name: str) -> str:
    """The blob as a C++ source: an `alignas(64) const` array for flash."""
    lines = [
        f"// Weight blob {source_name}, generated by codegen/sharp-convert --emit-cpp.",
        "// Flash-resident: load it with sharp::LoadWeightBlob(" + symbol + ", " + symbol + "_size, ...).",
        "#include <cstddef>",
        "#include <cstdint>",
        "",
        f"alignas(64) extern const uint8_t {symbol}[] = {{",
    ]
    # 16 bytes a line, "0xhh," each; vectorised: the blob is tens of MB.
    table = np.array([f"0x{b:02x},".encode() for b in range(256)], dtype="S5")
    data = np.frombuffer(blob, dtype=np.uint8)
    full = len(data) // 16 * 16
    rows = table[data[:full]].reshape(-1, 16).copy().view("S80").ravel().tolist()
    if full < len(data):
        rows.append(table[data[full:]].tobytes())
    body = "  " + b"\n  ".join(rows).decode()
    lines += [body, "};", f"extern const size_t {symbol}_size = {len(blob)};", ""]
    return "\n".join(lines)
