"""Fast CDR (XCDR1, little endian) encoders/decoders generated from the typestore definitions.

The dds backend's hot path: one generated Python function per message type (nested types call each other),
``struct`` for scalars, ``numpy`` ``tobytes``/``frombuffer`` for numeric sequences. Output is byte-identical
to rosbags' ``serialize_cdr`` (checked for every session type in ``tests/transport/test_cdr.py``) and the
decoders give the same dataclasses as ``deserialize_cdr``; big-endian input falls back to rosbags.
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from functools import cache
from typing import Any

import numpy as np
from rosbags.interfaces import Nodetype

from wingtunnel.msgs.convert import fields_of
from wingtunnel.msgs.typestore import TYPESTORE, msg_class

__all__ = ["decoder", "encoder", "header_stamp_ns"]

_FMT = {"bool": ("?", 1), "byte": ("B", 1), "char": ("B", 1), "int8": ("b", 1), "uint8": ("B", 1),
        "int16": ("h", 2), "uint16": ("H", 2), "int32": ("i", 4), "uint32": ("I", 4),
        "int64": ("q", 8), "uint64": ("Q", 8), "float32": ("f", 4), "float64": ("d", 8)}
_DTYPE = {"bool": "?", "byte": "u1", "char": "u1", "int8": "i1", "uint8": "u1", "int16": "<i2",
          "uint16": "<u2", "int32": "<i4", "uint32": "<u4", "int64": "<i8", "uint64": "<u8",
          "float32": "<f4", "float64": "<f8"}
_ZEROS = [b"\0" * i for i in range(8)]
_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")


def header_stamp_ns(data: bytes | bytearray | memoryview, offset: int = 0) -> int:
    """``header.stamp`` [ns] of a little-endian CDR message whose first field is a ``std_msgs/Header``, read
    in place (after the 4-byte encapsulation header: int32 sec, uint32 nanosec); ``offset``: where the CDR
    starts in ``data`` (e.g. inside a Foxglove message frame)."""
    sec, nsec = _STAMP.unpack_from(data, offset + 4)
    return int(sec * 1_000_000_000 + nsec)


def _ident(typename: str) -> str:
    return typename.replace("/", "__")


class _Gen:
    """Source generator for one type (and, recursively, the types it uses)."""

    def __init__(self) -> None:
        self.ns: dict[str, Any] = {"_ZEROS": _ZEROS, "_U32": _U32, "np": np, "struct": struct}
        self.done: set[str] = set()

    def _struct(self, fmt: str) -> str:
        name = "_S_" + {"?": "bool"}.get(fmt, fmt)
        if name not in self.ns:
            self.ns[name] = struct.Struct("<" + fmt)
        return name

    def build(self, typename: str) -> None:
        if typename in self.done:
            return
        self.done.add(typename)
        fields = fields_of(typename)
        for _name, (kind, rest) in fields:
            if kind == Nodetype.NAME:
                self.build(rest)
            elif kind in (Nodetype.ARRAY, Nodetype.SEQUENCE) and rest[0][0] == Nodetype.NAME:
                self.build(rest[0][1])
        ident = _ident(typename)
        self.ns["_C_" + ident] = msg_class(typename)
        enc = [f"def _enc_{ident}(m, out):"]
        dec = [f"def _dec_{ident}(b, p):"]
        names = []
        for name, (kind, rest) in fields:
            names.append(name)
            enc.extend("    " + ln for ln in self._enc_field(f"m.{name}", kind, rest))
            dec.extend("    " + ln for ln in self._dec_field(f"v_{name}", kind, rest))
        enc.append("    return None")
        args = ", ".join(f"v_{n}" for n in names)
        dec.append(f"    return _C_{ident}({args}), p")
        exec(compile("\n".join(enc) + "\n\n" + "\n".join(dec) + "\n", f"<cdr {typename}>", "exec"), self.ns)

    # --- encoding ---------------------------------------------------------------------------------------
    @staticmethod
    def _align(n: int) -> list[str]:
        if n == 1:
            return []
        return [f"r = (len(out) - 4) % {n}", f"if r: out += _ZEROS[{n} - r]"]

    def _enc_field(self, expr: str, kind: Any, rest: Any) -> list[str]:
        if kind == Nodetype.BASE:
            prim = rest[0]
            if prim in ("string", "wstring"):
                return [*self._align(4), f"s = {expr}.encode()", "out += _U32.pack(len(s) + 1)",
                        "out += s", "out += b'\\0'"]
            fmt, size = _FMT[prim]
            return [*self._align(size), f"out += {self._struct(fmt)}.pack({expr})"]
        if kind == Nodetype.NAME:
            return [f"_enc_{_ident(rest)}({expr}, out)"]
        sub, length = rest
        lines: list[str] = []
        if kind == Nodetype.SEQUENCE:
            lines += [f"seq = {expr}", *self._align(4), "out += _U32.pack(len(seq))"]
        else:
            lines += [f"seq = {expr}",
                      f"if len(seq) != {length}: raise ValueError('array field needs {length} elements')"]
        if sub[0] == Nodetype.BASE and sub[1][0] in _FMT:
            prim = sub[1][0]
            size = _FMT[prim][1]
            body = [*self._align(size)] if size > 1 else []
            body.append(f"out += np.asarray(seq, dtype='{_DTYPE[prim]}').tobytes()")
            if kind == Nodetype.SEQUENCE:
                lines.append("if len(seq):")
                lines.extend("    " + ln for ln in body)
            else:
                lines.extend(body)
            return lines
        inner = self._enc_field("e", sub[0], sub[1])
        lines.append("for e in seq:")
        lines.extend("    " + ln for ln in inner)
        return lines

    # --- decoding ---------------------------------------------------------------------------------------
    @staticmethod
    def _dalign(n: int) -> list[str]:
        if n == 1:
            return []
        return [f"r = (p - 4) % {n}", f"if r: p += {n} - r"]

    def _dec_field(self, var: str, kind: Any, rest: Any) -> list[str]:
        if kind == Nodetype.BASE:
            prim = rest[0]
            if prim in ("string", "wstring"):
                return [*self._dalign(4), "n = _U32.unpack_from(b, p)[0]",
                        f"{var} = b[p + 4:p + 3 + n].decode()", "p += 4 + n"]
            fmt, size = _FMT[prim]
            return [*self._dalign(size), f"{var} = {self._struct(fmt)}.unpack_from(b, p)[0]", f"p += {size}"]
        if kind == Nodetype.NAME:
            return [f"{var}, p = _dec_{_ident(rest)}(b, p)"]
        sub, length = rest
        lines: list[str] = []
        if kind == Nodetype.SEQUENCE:
            lines += [*self._dalign(4), "cnt = _U32.unpack_from(b, p)[0]", "p += 4"]
        else:
            lines += [f"cnt = {length}"]
        if sub[0] == Nodetype.BASE and sub[1][0] in _FMT:
            prim = sub[1][0]
            size = _FMT[prim][1]
            body = [*self._dalign(size)] if size > 1 else []
            if kind == Nodetype.SEQUENCE and body:
                lines.append("if cnt:")
                lines.extend("    " + ln for ln in body)
            else:
                lines.extend(body)
            lines += [f"{var} = np.frombuffer(b, dtype='{_DTYPE[prim]}', count=cnt, offset=p).copy()"
                      + (".astype(np.bool_)" if prim == "bool" else ""),
                      f"p += cnt * {size}"]
            return lines
        inner = self._dec_field("e", sub[0], sub[1])
        lines += [f"{var} = []", "for _ in range(cnt):"]
        lines.extend("    " + ln for ln in inner)
        lines.append(f"    {var}.append(e)")
        return lines


@cache
def _generated(typename: str) -> dict[str, Any]:
    gen = _Gen()
    gen.build(typename)
    return gen.ns


@cache
def encoder(typename: str) -> Callable[[Any], bytes]:
    """``encoder(typename)(msg) -> bytes`` (4-byte CDR_LE encapsulation header + payload)."""
    enc = _generated(typename)["_enc_" + _ident(typename)]

    def encode(msg: Any) -> bytes:
        out = bytearray(b"\x00\x01\x00\x00")
        enc(msg, out)
        return bytes(out)

    return encode


@cache
def decoder(typename: str) -> Callable[[bytes], Any]:
    """``decoder(typename)(data) -> dataclass``; big-endian data is handed to rosbags."""
    dec = _generated(typename)["_dec_" + _ident(typename)]

    def decode(data: bytes) -> Any:
        if data[1] != 1:
            return TYPESTORE.deserialize_cdr(bytes(data), typename)
        return dec(data, 4)[0]

    return decode
