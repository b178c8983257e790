"""Fast CDR (XCDR1, little endian) encoders/decoders generated from the typestore definitions.

The dds backend's hot path: one generated decoder and one encoder per message type, with the fields of nested
types inlined (the types held in sequences get their own functions). The generator knows the stream alignment
statically from the encapsulation header up to the first string or sequence, and again after each alignment
it emits, so a run of consecutive fixed-size fields is one ``struct`` call with its padding in the format
(a ``Range``: three calls instead of nine). ``numpy`` ``tobytes``/``frombuffer`` for numeric sequences,
one ``struct`` call for short float64 sequences. Output is byte-identical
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


_F8: dict[int, struct.Struct] = {}


def _unpack_f8(count: int, data: bytes, offset: int) -> tuple[float, ...]:
    """``count`` little-endian float64 at ``offset`` (one cached ``struct.Struct`` per count)."""
    s = _F8.get(count)
    if s is None:
        s = _F8[count] = struct.Struct(f"<{count}d")
    return s.unpack_from(data, offset)


def _big_endian_decoder(typename: str) -> Callable[[bytes], Any]:
    def decode(data: bytes) -> Any:
        return TYPESTORE.deserialize_cdr(bytes(data), typename)

    return decode


def _ident(typename: str) -> str:
    return typename.replace("/", "__")


class _Align:
    """What the generator knows statically about the stream position: ``(pos - 4) % mod == res``
    (``mod`` 1 = nothing known, e.g. after a string)."""

    __slots__ = ("mod", "res")

    def __init__(self, mod: int, res: int = 0) -> None:
        self.mod, self.res = mod, res

    def pad(self, a: int) -> int | None:
        """Padding before a field of alignment ``a`` when known statically, else ``None``."""
        if a <= self.mod:
            return -self.res % a
        return None

    def advance(self, nbytes: int) -> None:
        self.res = (self.res + nbytes) % self.mod

    def aligned(self, a: int) -> None:
        """A run-time alignment to ``a`` was emitted."""
        if a > self.mod:
            self.mod, self.res = a, 0
        else:
            self.res = 0


class _Run:
    """Consecutive fixed-size fields read or written with one ``struct`` call (padding as ``x``)."""

    def __init__(self) -> None:
        self.fmt = ""
        self.items: list[str] = []  # decode: target variables; encode: value expressions
        self.size = 0

    def add(self, pad: int, fmt: str, size: int, item: str) -> None:
        self.fmt += "x" * pad + fmt
        self.size += pad + size
        self.items.append(item)


class _Gen:
    """Source generator for one type (and, recursively, the types its sequences hold).

    Each message type gets one decoder and one encoder function, with the fields of nested (non-sequence)
    types inlined. The generator tracks the stream alignment statically where it can (from the 4-byte
    encapsulation header to the first string or sequence, then from each alignment it emits), so a run of
    consecutive fixed-size fields is one ``struct`` call with its padding in the format.
    """

    def __init__(self) -> None:
        self.ns: dict[str, Any] = {"_ZEROS": _ZEROS, "_U32": _U32, "np": np, "struct": struct,
                                   "_unpack_f8": _unpack_f8}
        self.done: set[str] = set()
        self._k = 0

    def _struct(self, fmt: str) -> str:
        key = "_S_" + fmt.replace("?", "o")
        if key not in self.ns:
            self.ns[key] = struct.Struct("<" + fmt)
        return key

    def _var(self, stem: str) -> str:
        self._k += 1
        return f"{stem}{self._k}"

    def build(self, typename: str) -> None:
        """``_dec_<T>(b, p)``/``_enc_<T>(m, out)`` (any start position) and ``_dectop_<T>(b)`` (the message
        at offset 4 of ``b``) for ``typename``; the types its sequences hold get their own functions."""
        if typename in self.done:
            return
        self.done.add(typename)
        ident = _ident(typename)
        self.ns["_big_" + ident] = _big_endian_decoder(typename)
        for name, start in ((f"_dec_{ident}(b, p)", _Align(1)), (f"_dectop_{ident}(b)", _Align(8))):
            lines: list[str] = [] if "(b, p)" in name else [f"if b[1] != 1: return _big_{ident}(b)", "p = 4"]
            run = _Run()
            expr = self._dec_type(typename, lines, run, start)
            self._flush_dec(lines, run)
            ret = f"return {expr}, p" if "(b, p)" in name else f"return {expr}"
            self._exec(f"def {name}:", [*lines, ret], typename)
        lines = []
        run = _Run()
        self._enc_type(typename, "m", lines, run, _Align(1))
        self._flush_enc(lines, run)
        self._exec(f"def _enc_{ident}(m, out):", [*lines, "return None"], typename)
        lines = []
        run = _Run()
        self._enc_type(typename, "m", lines, run, _Align(8))
        self._flush_enc(lines, run)
        self._exec(f"def _enctop_{ident}(m, out):", [*lines, "return None"], typename)

    def _exec(self, head: str, body: list[str], typename: str) -> None:
        src = "\n".join([head, *("    " + ln for ln in body)]) + "\n"
        exec(compile(src, f"<cdr {typename}>", "exec"), self.ns)

    def _sequence_types(self, sub: Any) -> None:
        if sub[0] == Nodetype.NAME:
            self.build(sub[1])

    # --- decoding ---------------------------------------------------------------------------------------
    def _flush_dec(self, lines: list[str], run: _Run) -> None:
        if run.items:
            targets = ", ".join(run.items) + ("," if len(run.items) == 1 else "")
            lines += [f"{targets} = {self._struct(run.fmt)}.unpack_from(b, p)", f"p += {run.size}"]
        elif run.size:
            lines.append(f"p += {run.size}")
        run.__init__()  # type: ignore[misc]

    def _dec_fixed(self, lines: list[str], run: _Run, al: _Align, fmt: str, size: int, var: str) -> None:
        self._fixed(lines, run, al, fmt, size, var, encode=False)

    @staticmethod
    def _align_code(size: int, pad: int | None, encode: bool) -> list[str]:
        """Code that pads the stream to ``size``: ``pad`` bytes when known statically, else at run time."""
        if pad is None:
            if encode:
                return [f"r = (len(out) - 4) % {size}", f"if r: out += _ZEROS[{size} - r]"]
            return [f"r = (p - 4) % {size}", f"if r: p += {size} - r"]
        if pad:
            return [f"out += _ZEROS[{pad}]"] if encode else [f"p += {pad}"]
        return []

    def _fixed(self, lines: list[str], run: _Run, al: _Align, fmt: str, size: int, item: str, *,
               encode: bool) -> None:
        """Add one fixed-size field to ``run``: its padding statically when the alignment is known, else
        flush the run and align at run time first."""
        pad = al.pad(size)
        if pad is None:
            (self._flush_enc if encode else self._flush_dec)(lines, run)
            lines += self._align_code(size, None, encode)
            al.aligned(size)
            pad = 0
        run.add(pad, fmt, size, item)
        al.advance(pad + size)

    def _dec_type(self, typename: str, lines: list[str], run: _Run, al: _Align) -> str:
        """Emit the reads of ``typename``'s fields; return the expression that builds the message."""
        ident = _ident(typename)
        self.ns["_C_" + ident] = msg_class(typename)
        args = [self._dec_field(kind, rest, lines, run, al) for _name, (kind, rest) in fields_of(typename)]
        return f"_C_{ident}({', '.join(args)})"

    def _dec_field(self, kind: Any, rest: Any, lines: list[str], run: _Run, al: _Align) -> str:
        if kind == Nodetype.NAME:
            return self._dec_type(rest, lines, run, al)
        if kind == Nodetype.BASE:
            prim = rest[0]
            v = self._var("v")
            if prim in ("string", "wstring"):
                n = self._var("n")
                self._dec_fixed(lines, run, al, "I", 4, n)
                self._flush_dec(lines, run)
                lines += [f"{v} = b[p:p + {n} - 1].decode()", f"p += {n}"]
                al.mod, al.res = 1, 0
                return v
            fmt, size = _FMT[prim]
            self._dec_fixed(lines, run, al, fmt, size, v)
            return v
        sub, length = rest
        v = self._var("v")
        cnt = self._var("c")
        if kind == Nodetype.SEQUENCE:
            self._dec_fixed(lines, run, al, "I", 4, cnt)
        self._flush_dec(lines, run)
        if kind != Nodetype.SEQUENCE:
            lines.append(f"{cnt} = {length}")
        if sub[0] == Nodetype.BASE and sub[1][0] in _FMT:
            prim = sub[1][0]
            size = _FMT[prim][1]
            body = self._align_code(size, al.pad(size), False) if size > 1 else []
            if kind == Nodetype.SEQUENCE and body:
                lines.append(f"if {cnt}:")
                lines.extend("    " + ln for ln in body)
            else:
                lines.extend(body)
            if prim == "float64":  # short float64 sequences (JointState): one struct call is faster
                lines.append(f"{v} = np.array(_unpack_f8({cnt}, b, p)) if {cnt} <= 64 else "
                             f"np.frombuffer(b, dtype='<f8', count={cnt}, offset=p).copy()")
            else:
                lines.append(f"{v} = np.frombuffer(b, dtype='{_DTYPE[prim]}', count={cnt}, offset=p).copy()"
                             + (".astype(np.bool_)" if prim == "bool" else ""))
            lines.append(f"p += {cnt} * {size}")
            if kind == Nodetype.SEQUENCE or size > al.mod or al.pad(size) is None:
                al.mod, al.res = min(size, 4) if kind == Nodetype.SEQUENCE else size, 0
            else:
                al.advance((al.pad(size) or 0) + length * size)
            return v
        lines += [f"{v} = []", f"for _ in range({cnt}):"]
        if sub[0] == Nodetype.NAME:
            self._sequence_types(sub)
            lines.append(f"    e, p = _dec_{_ident(sub[1])}(b, p)")
        else:  # strings
            inner: list[str] = []
            inner_run = _Run()
            e = self._dec_field(sub[0], sub[1], inner, inner_run, _Align(1))
            self._flush_dec(inner, inner_run)
            lines.extend("    " + ln for ln in [*inner, f"e = {e}"])
        lines.append(f"    {v}.append(e)")
        al.mod, al.res = 1, 0
        return v

    # --- encoding ---------------------------------------------------------------------------------------
    def _flush_enc(self, lines: list[str], run: _Run) -> None:
        if run.items:
            lines.append(f"out += {self._struct(run.fmt)}.pack({', '.join(run.items)})")
        elif run.size:
            lines.append(f"out += _ZEROS[{run.size}]")
        run.__init__()  # type: ignore[misc]

    def _enc_fixed(self, lines: list[str], run: _Run, al: _Align, fmt: str, size: int, expr: str) -> None:
        self._fixed(lines, run, al, fmt, size, expr, encode=True)

    def _enc_type(self, typename: str, expr: str, lines: list[str], run: _Run, al: _Align) -> None:
        for name, (kind, rest) in fields_of(typename):
            self._enc_field(f"{expr}.{name}", kind, rest, lines, run, al)

    def _enc_field(self, expr: str, kind: Any, rest: Any, lines: list[str], run: _Run, al: _Align) -> None:
        if kind == Nodetype.NAME:
            self._enc_type(rest, expr, lines, run, al)
            return
        if kind == Nodetype.BASE:
            prim = rest[0]
            if prim in ("string", "wstring"):
                s = self._var("s")
                lines.append(f"{s} = {expr}.encode()")
                self._enc_fixed(lines, run, al, "I", 4, f"len({s}) + 1")
                self._flush_enc(lines, run)
                lines += [f"out += {s}", "out += b'\\0'"]
                al.mod, al.res = 1, 0
                return
            fmt, size = _FMT[prim]
            self._enc_fixed(lines, run, al, fmt, size, expr)
            return
        sub, length = rest
        seq = self._var("q")
        lines.append(f"{seq} = {expr}")
        if kind == Nodetype.SEQUENCE:
            self._enc_fixed(lines, run, al, "I", 4, f"len({seq})")
        else:
            lines.append(f"if len({seq}) != {length}: "
                         f"raise ValueError('array field needs {length} elements')")
        self._flush_enc(lines, run)
        if sub[0] == Nodetype.BASE and sub[1][0] in _FMT:
            prim = sub[1][0]
            size = _FMT[prim][1]
            body = self._align_code(size, al.pad(size), True) if size > 1 else []
            body.append(f"out += np.asarray({seq}, dtype='{_DTYPE[prim]}').tobytes()")
            if kind == Nodetype.SEQUENCE:
                lines.append(f"if len({seq}):")
                lines.extend("    " + ln for ln in body)
                al.mod, al.res = min(size, 4), 0
            else:
                lines.extend(body)
                if size > al.mod:
                    al.mod, al.res = size, 0
                else:
                    al.advance((al.pad(size) or 0) + length * size)
            return
        lines.append(f"for e in {seq}:")
        if sub[0] == Nodetype.NAME:
            self._sequence_types(sub)
            lines.append(f"    _enc_{_ident(sub[1])}(e, out)")
        else:  # strings
            inner: list[str] = []
            inner_run = _Run()
            self._enc_field("e", sub[0], sub[1], inner, inner_run, _Align(1))
            self._flush_enc(inner, inner_run)
            lines.extend("    " + ln for ln in inner)
        al.mod, al.res = 1, 0


@cache
def _generated(typename: str) -> dict[str, Any]:
    gen = _Gen()
    gen.build(typename)
    return gen.ns


@cache
def encoder(typename: str) -> Callable[[Any], bytes]:
    """``encoder(typename)(msg) -> bytes`` (4-byte CDR_LE encapsulation header + payload)."""
    enc = _generated(typename)["_enctop_" + _ident(typename)]

    def encode(msg: Any) -> bytes:
        out = bytearray(b"\x00\x01\x00\x00")
        enc(msg, out)
        return bytes(out)

    return encode


@cache
def decoder(typename: str) -> Callable[[bytes], Any]:
    """``decoder(typename)(data) -> dataclass``; big-endian data is handed to rosbags."""
    dec: Callable[[bytes], Any] = _generated(typename)["_dectop_" + _ident(typename)]
    return dec
