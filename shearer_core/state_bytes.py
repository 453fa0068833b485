"""Serialized FMU states as data: a versioned, checksummed byte layout that
decodes only into None, bool, int, float, str, list and dict, and a schema
check of the decoded tree (the pythonfmu FMUs' fmi2SerializeFMUstate).

    magic     8 bytes  b"SHRSTATE"
    version   u16      FORMAT_VERSION
    token     u16 length + UTF-8: which build of which FMU wrote it
    body      u32 length + the tagged value below
    checksum  u32      CRC-32 of everything before it

All integers little-endian. The body is one value, tag byte first:
`N` None, `T` true, `F` false, `i` int64, `d` IEEE double (8 bytes, so every
float, NaN payloads and -0.0 included, comes back bit for bit), `s` u32 length
+ UTF-8, `l` u32 count + values, `m` u32 count + key/value pairs (keys str or
int, no duplicates). The decoder is a plain parser: no pickle, marshal, eval
or import, nothing but these builtins can come out of it. CRC-32 catches
every flipped bit and truncation; it is no signature (bytes are refused or
accepted, never executed, so forging a valid state gains nothing but a state).
"""
from __future__ import annotations

import math
import struct
import zlib

MAGIC = b"SHRSTATE"
FORMAT_VERSION = 1
MAX_DEPTH = 16         # nesting of lists and dicts a state may have
_HEAD = struct.Struct("<8sHH")   # magic, version, token length
_U32 = struct.Struct("<I")
_I64 = struct.Struct("<q")
_F64 = struct.Struct("<d")


class StateBytesError(ValueError):
    """Bytes that are no state of this build: the message says what is wrong."""


# -- writing ---------------------------------------------------------------------------------
def encode(value, token: str) -> bytes:
    """The serialized form of `value` (None, bool, int, float, str, sequences, dicts
    with str or int keys), stamped with `token`."""
    body = bytearray()
    _put(body, value, 0)
    token_bytes = token.encode("utf-8")
    out = bytearray(_HEAD.pack(MAGIC, FORMAT_VERSION, len(token_bytes)))
    out += token_bytes + _U32.pack(len(body)) + body
    out += _U32.pack(zlib.crc32(out))
    return bytes(out)


def _put(out, value, depth):
    if depth > MAX_DEPTH:
        raise TypeError(f"a state nested deeper than {MAX_DEPTH}")
    if value is None:
        out += b"N"
    elif value is True or value is False:
        out += b"T" if value else b"F"
    elif isinstance(value, int):
        out += b"i" + _I64.pack(value)
    elif isinstance(value, float):
        out += b"d" + _F64.pack(value)
    elif isinstance(value, str):
        data = value.encode("utf-8")
        out += b"s" + _U32.pack(len(data)) + data
    elif isinstance(value, (list, tuple)):
        out += b"l" + _U32.pack(len(value))
        for item in value:
            _put(out, item, depth + 1)
    elif isinstance(value, dict):
        out += b"m" + _U32.pack(len(value))
        for key, item in value.items():
            if not isinstance(key, (str, int)) or isinstance(key, bool):
                raise TypeError(f"a state's dict key must be str or int, not {type(key).__name__}")
            _put(out, key, depth + 1)
            _put(out, item, depth + 1)
    else:
        raise TypeError(f"a state holds only plain data, not {type(value).__name__}")


# -- reading ---------------------------------------------------------------------------------
def decode(data: bytes, token: str):
    """The value `encode(value, token)` wrote. StateBytesError naming what is wrong
    (not a state, another format version or build, checksum, truncated, malformed)."""
    data = bytes(data)
    if data[:8] != MAGIC[:len(data)] or not data:
        raise StateBytesError("not a serialized state of this FMU (no SHRSTATE magic)")
    if len(data) < _HEAD.size:
        raise StateBytesError(f"truncated: {len(data)} bytes end inside the header")
    _, version, token_length = _HEAD.unpack_from(data)
    if version != FORMAT_VERSION:
        raise StateBytesError(f"state format version {version} (or damaged bytes): this FMU reads "
                              f"version {FORMAT_VERSION}")
    at = _HEAD.size + token_length
    if len(data) < at + _U32.size + _U32.size:
        raise StateBytesError(f"truncated: {len(data)} bytes end inside the header")
    body_length = _U32.unpack_from(data, at)[0]
    end = at + _U32.size + body_length
    if len(data) != end + _U32.size:
        raise StateBytesError(f"truncated or padded: {len(data)} bytes where the header says "
                              f"{end + _U32.size}")
    if zlib.crc32(data[:end]) != _U32.unpack_from(data, end)[0]:
        raise StateBytesError("checksum mismatch (damaged bytes)")
    theirs = data[_HEAD.size:at].decode("utf-8", errors="replace")
    if theirs != token:
        raise StateBytesError(f"a state of another build or FMU ({theirs!r}, this is {token!r})")
    value, stop = _Reader(data, end).value(at + _U32.size, 0)
    if stop != end:
        raise StateBytesError(f"malformed body: {end - stop} bytes after the value")
    return value


class _Reader:
    def __init__(self, data, end):
        self.data, self.end = data, end

    def take(self, at, n):
        if at + n > self.end:
            raise StateBytesError(f"malformed body: a value runs past its end at byte {at}")
        return self.data[at:at + n], at + n

    def value(self, at, depth):
        if depth > MAX_DEPTH:
            raise StateBytesError(f"malformed body: nested deeper than {MAX_DEPTH}")
        tag, at = self.take(at, 1)
        if tag == b"N":
            return None, at
        if tag in (b"T", b"F"):
            return tag == b"T", at
        if tag == b"i":
            raw, at = self.take(at, 8)
            return _I64.unpack(raw)[0], at
        if tag == b"d":
            raw, at = self.take(at, 8)
            return _F64.unpack(raw)[0], at
        if tag in (b"s", b"l", b"m"):
            raw, at = self.take(at, 4)
            count = _U32.unpack(raw)[0]
            if tag == b"s":
                raw, at = self.take(at, count)
                try:
                    return raw.decode("utf-8"), at
                except UnicodeDecodeError:
                    raise StateBytesError(f"malformed body: text that is not UTF-8 at byte {at - count}") from None
            if count > self.end - at:   # every item takes a byte at least
                raise StateBytesError(f"malformed body: {count} items cannot fit at byte {at}")
            if tag == b"l":
                items = []
                for _ in range(count):
                    item, at = self.value(at, depth + 1)
                    items.append(item)
                return items, at
            mapping = {}
            for _ in range(count):
                key_at = at
                key, at = self.value(at, depth + 1)
                if type(key) not in (str, int) or key in mapping:
                    raise StateBytesError(f"malformed body: a bad or repeated dict key at byte {key_at}")
                mapping[key], at = self.value(at, depth + 1)
            return mapping, at
        raise StateBytesError(f"malformed body: unknown tag {tag!r} at byte {at - 1}")


# -- what a state must look like -------------------------------------------------------------
# A schema is FLOAT, INT, BOOL, TEXT, Optional(schema), OneOf(schema, ...),
# Floats(n) (a list of n floats, n None for any length) or Record({key: schema})
# (a dict with exactly those keys). check() raises ValueError naming the place.
# Every fmi2SetFMUstate checks its state: the accepting path builds no string.
class Scalar:
    def __init__(self, name, kind):
        self.name, self.kind = name, kind

    def problem(self, value):
        """None, or (where below this level, what is wrong)."""
        if type(value) is not self.kind:
            return "", f"is {_kind(value)}, not {self.name}"
        return None


FLOAT, INT, BOOL, TEXT = Scalar("float", float), Scalar("int", int), Scalar("bool", bool), Scalar("str", str)


class Optional:
    def __init__(self, schema):
        self.schema = schema

    def problem(self, value):
        return None if value is None else self.schema.problem(value)


class OneOf:
    def __init__(self, *schemas):
        self.schemas = schemas

    def problem(self, value):
        problems = []
        for option in self.schemas:
            problem = option.problem(value)
            if problem is None:
                return None
            problems.append(problem)
        return "", " or ".join(f"{where} {what}".lstrip() for where, what in problems)


class Floats:
    def __init__(self, n=None, finite=False):
        self.n, self.finite = n, finite

    def problem(self, value):
        if type(value) not in (list, tuple):
            return "", f"is {_kind(value)}, not a list of floats"
        if self.n is not None and len(value) != self.n:
            return "", f"has {len(value)} items, not {self.n}"
        if not all(type(x) is float for x in value):
            bad = next(i for i, x in enumerate(value) if type(x) is not float)
            return f"[{bad}]", f"is {_kind(value[bad])}, not float"
        if self.finite and not all(map(math.isfinite, value)):
            return "", "holds a value that is not finite"
        return None


class Record:
    def __init__(self, fields: dict):
        self.fields = dict(fields)
        self.keys = self.fields.keys()

    def problem(self, value):
        if type(value) is not dict:
            return "", f"is {_kind(value)}, not a record"
        if value.keys() != self.keys:
            missing = [k for k in self.fields if k not in value]
            extra = [k for k in value if k not in self.fields]
            return "", f"has keys missing {missing!r} and unexpected {extra!r}"
        for key, field in self.fields.items():
            problem = field.problem(value[key])
            if problem is not None:
                return f"[{key!r}]{problem[0]}", problem[1]
        return None


def check(value, schema, where="state") -> None:
    """ValueError unless `value` has exactly the shape and types of `schema`
    (sequences may be lists or tuples; an int is no float and a bool no int)."""
    problem = schema.problem(value)
    if problem is not None:
        raise ValueError(f"{where}{problem[0]} {problem[1]}")


def _kind(value) -> str:
    name = type(value).__name__
    return "None" if value is None else f"{'an' if name[0] in 'aeiou' else 'a'} {name}"
