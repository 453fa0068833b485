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
FLOAT, INT, BOOL, TEXT = "float", "int", "bool", "str"


class Optional:
    def __init__(self, schema):
        self.schema = schema


class OneOf:
    def __init__(self, *schemas):
        self.schemas = schemas


class Floats:
    def __init__(self, n=None, finite=False):
        self.n, self.finite = n, finite


class Record:
    def __init__(self, fields: dict):
        self.fields = dict(fields)


_SCALARS = {FLOAT: float, INT: int, BOOL: bool, TEXT: str}


def check(value, schema, where="state") -> None:
    """ValueError unless `value` has exactly the shape and types of `schema`
    (sequences may be lists or tuples; an int is no float and a bool no int)."""
    if isinstance(schema, str):
        if type(value) is not _SCALARS[schema]:
            raise ValueError(f"{where} is {_kind(value)}, not {schema}")
    elif isinstance(schema, Optional):
        if value is not None:
            check(value, schema.schema, where)
    elif isinstance(schema, OneOf):
        problems = []
        for option in schema.schemas:
            try:
                return check(value, option, where)
            except ValueError as error:
                problems.append(str(error))
        raise ValueError(" or ".join(problems))
    elif isinstance(schema, Floats):
        if type(value) not in (list, tuple):
            raise ValueError(f"{where} is {_kind(value)}, not a list of floats")
        if schema.n is not None and len(value) != schema.n:
            raise ValueError(f"{where} has {len(value)} items, not {schema.n}")
        if not all(type(x) is float for x in value):
            bad = next(i for i, x in enumerate(value) if type(x) is not float)
            raise ValueError(f"{where}[{bad}] is {_kind(value[bad])}, not float")
        if schema.finite and not all(math.isfinite(x) for x in value):
            raise ValueError(f"{where} holds a value that is not finite")
    elif isinstance(schema, Record):
        if type(value) is not dict:
            raise ValueError(f"{where} is {_kind(value)}, not a record")
        if value.keys() != schema.fields.keys():
            missing = [k for k in schema.fields if k not in value]
            extra = [k for k in value if k not in schema.fields]
            raise ValueError(f"{where} has keys missing {missing!r} and unexpected {extra!r}")
        for key, field in schema.fields.items():
            check(value[key], field, f"{where}[{key!r}]")
    else:
        raise TypeError(f"not a schema: {schema!r}")


def _kind(value) -> str:
    return "None" if value is None else f"a {type(value).__name__}"
