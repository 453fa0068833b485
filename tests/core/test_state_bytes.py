"""shearer_core.state_bytes: serialized FMU states are data. Every float comes back
bit for bit; anything else than this build's bytes (damaged, cut, foreign,
crafted) is refused with a message saying what is wrong, and no bytes can
make the decoder build an object or run code."""
from __future__ import annotations

import math
import pickle
import random
import struct

import pytest

from shearer_core import state_bytes
from shearer_core.state_bytes import (BOOL, FLOAT, INT, TEXT, Floats, OneOf, Optional, Record,
                                      StateBytesError, check, decode, encode)

TOKEN = "coal_shearer_fmu_0123456789ab.CoalShearer"
ODD_FLOATS = [0.0, -0.0, math.inf, -math.inf, math.nan, 5e-324, -1.7976931348623157e308,
              struct.unpack("<d", bytes.fromhex("0100000000f8ff7f"))[0],   # a NaN with a payload
              0.1, 1 / 3]


def _bits(x):
    return struct.pack("<d", x)


def _state():
    """Shaped as a CoalShearer state (the FMU tests cover the real ones)."""
    return {"values": {"real": [float(i) / 7 for i in range(60)] + ODD_FLOATS, "other": {60: True, 61: "a.csv"},
                       "fixed": True},
            "init_error": None, "start_time": 0.25,
            "stepper": {"x": [1e-3 * i for i in range(10)], "time": 1.5, "last_substeps": 3,
                        "applied_F_cyl": [-2.0, 3.5]},
            "port": (0.1, -0.2, 0.3, -0.4), "note": "ünïcode ✓"}


def test_a_round_trip_gives_every_float_bit_for_bit():
    back = decode(encode(_state(), TOKEN), TOKEN)
    real = back["values"]["real"]
    assert [_bits(x) for x in real] == [_bits(x) for x in _state()["values"]["real"]]
    assert _bits(real[61]) == _bits(-0.0) != _bits(0.0)
    assert back["values"]["other"] == {60: True, 61: "a.csv"} and back["note"] == "ünïcode ✓"
    assert back["port"] == [0.1, -0.2, 0.3, -0.4]          # sequences come back as lists
    assert type(back["stepper"]["last_substeps"]) is int and back["init_error"] is None


def test_only_plain_data_is_written():
    for bad in (object(), {1.5: 0.0}, {True: 1}, b"bytes", {1, 2}):
        with pytest.raises(TypeError):
            encode({"x": bad}, TOKEN)


def test_every_truncation_is_refused_as_truncated():
    data = encode(_state(), TOKEN)
    for n in range(1, len(data)):
        with pytest.raises(StateBytesError, match="truncated"):
            decode(data[:n], TOKEN)
    with pytest.raises(StateBytesError, match="no SHRSTATE magic"):
        decode(b"", TOKEN)
    with pytest.raises(StateBytesError, match="padded"):
        decode(data + b"\0", TOKEN)


def test_every_flipped_bit_is_refused():
    data = encode(_state(), TOKEN)
    for i in range(8 * len(data)):
        flipped = bytearray(data)
        flipped[i // 8] ^= 1 << (i % 8)
        with pytest.raises(StateBytesError):
            decode(bytes(flipped), TOKEN)


@pytest.mark.parametrize("token", ["coal_shearer_fmu_ba9876543210.CoalShearer",   # another build
                                   "cutting_load_fmu_0123456789ab.CuttingLoad"])   # another FMU
def test_another_build_or_fmu_is_refused_by_name(token):
    with pytest.raises(StateBytesError, match="another build or FMU") as refused:
        decode(encode(_state(), token), TOKEN)
    assert token in str(refused.value)


def test_another_format_version_is_refused():
    data = bytearray(encode(_state(), TOKEN))
    data[8:10] = struct.pack("<H", state_bytes.FORMAT_VERSION + 1)
    with pytest.raises(StateBytesError, match="format version 2"):
        decode(bytes(data), TOKEN)


def test_random_bytes_are_refused():
    rng = random.Random(19)
    for n in (0, 1, 7, 12, 100, 5000):
        with pytest.raises(StateBytesError, match="no SHRSTATE magic"):
            decode(bytes(rng.randrange(256) for _ in range(n)), TOKEN)
    # random bodies behind a valid header and checksum: refused as malformed, never an exception of another kind
    for _ in range(300):
        body = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 60)))
        data = _framed(body)
        try:
            decode(data, TOKEN)
        except StateBytesError as error:
            assert "malformed body" in str(error)


def _framed(body, token=TOKEN):
    """Bytes with a valid header and checksum around any body (what a forger can make)."""
    import zlib
    raw = token.encode()
    out = struct.pack("<8sHH", b"SHRSTATE", 1, len(raw)) + raw + struct.pack("<I", len(body)) + body
    return out + struct.pack("<I", zlib.crc32(out))


class _Exploit:
    def __init__(self, path):
        self.path = path

    def __reduce__(self):
        return (open, (self.path, "w"))


def test_a_crafted_pickle_is_refused_and_creates_no_file(tmp_path):
    target = tmp_path / "pwned"
    crafted = pickle.dumps(_Exploit(str(target)), protocol=4)
    with pytest.raises(StateBytesError, match="no SHRSTATE magic"):
        decode(crafted, TOKEN)
    # inside a valid frame too: pickle opcodes are no tags of the body
    with pytest.raises(StateBytesError, match="malformed body"):
        decode(_framed(crafted), TOKEN)
    assert not target.exists()
    pickle.loads(crafted)            # the bytes do what they say (so the test above can fail)
    assert target.exists()


@pytest.mark.parametrize("body, problem", [
    (b"l\xff\xff\xff\xff", "cannot fit"),                  # a count the bytes cannot hold
    (b"m\x02\x00\x00\x00NNNN", "bad or repeated dict key"),  # None as key
    (b"m\x02\x00\x00\x00i" + bytes(8) + b"Ni" + bytes(8) + b"N", "bad or repeated dict key"),
    (b"s\x02\x00\x00\x00\xff\xfe", "not UTF-8"),
    (b"l\x01\x00\x00\x00" * 40 + b"N", "nested deeper"),
    (b"NN", "bytes after the value"),
    (b"d\x00\x00", "runs past its end"),
    (b"c", "unknown tag"),
])
def test_malformed_bodies_are_refused_by_name(body, problem):
    with pytest.raises(StateBytesError, match=problem):
        decode(_framed(body), TOKEN)


SCHEMA = Record({"a": FLOAT, "n": INT, "flag": BOOL, "name": Optional(TEXT), "xs": Floats(3, finite=True),
                 "any": Floats(), "either": OneOf(Floats(0), Floats(1)), "sub": Record({1: BOOL, 2: TEXT})})
GOOD = {"a": 1.0, "n": 2, "flag": False, "name": None, "xs": [1.0, 2.0, 3.0], "any": (), "either": [0.5],
        "sub": {1: True, 2: ""}}


def test_the_schema_accepts_its_shape():
    check(GOOD, SCHEMA)
    check(dict(GOOD, name="x", xs=(1.0, 2.0, 3.0), any=[math.nan]), SCHEMA)


@pytest.mark.parametrize("change, problem", [
    ({"a": 1}, r"\['a'\] is an int, not float"),
    ({"n": 2.0}, r"\['n'\] is a float, not int"),
    ({"n": True}, r"\['n'\] is a bool, not int"),
    ({"flag": 0}, r"\['flag'\] is an int, not bool"),
    ({"name": 3.0}, r"\['name'\] is a float, not str"),
    ({"xs": [1.0, 2.0]}, r"\['xs'\] has 2 items, not 3"),
    ({"xs": [1.0, 2.0, 3]}, r"\['xs'\]\[2\] is an int, not float"),
    ({"xs": [1.0, math.inf, 3.0]}, "not finite"),
    ({"xs": {"a": 1.0}}, "not a list of floats"),
    ({"either": [0.5, 0.5]}, "has 2 items, not 0 or .* not 1"),
    ({"sub": {1: True}}, r"missing \[2\]"),
    ({"sub": {1: True, 2: "", 3: ""}}, r"unexpected \[3\]"),
    ({"sub": [True, ""]}, "not a record"),
])
def test_the_schema_refuses_anything_else_by_place(change, problem):
    with pytest.raises(ValueError, match=problem):
        check(dict(GOOD, **change), SCHEMA)

