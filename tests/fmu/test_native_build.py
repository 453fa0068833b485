"""One native build for both FMI versions (shearer_host.native): the version's Version record holds
what differs (front, standard headers, the front's generated header, targets, token format); the
instance layer, the shared headers and the generated kernel are the same files in both FMUs."""
from __future__ import annotations

import re

from shearer_host import native


def _sources(folder, fmi):
    token = native.write_sources(folder, fmi)
    return token, {p.name: p.read_bytes() for p in folder.iterdir()}


def test_both_versions_ship_the_same_instance_code_and_their_own_front(tmp_path):
    (token2, two), (token3, three) = (_sources(tmp_path / f"fmi{v}", v) for v in (2, 3))
    own = {v.fmi: {v.front.name, *v.fmi_headers, v.front_header} for v in (native.FMI2, native.FMI3)}
    generated = {native.CONFIG, "buildDescription.xml"}   # each carries its version's token or units
    shared = set(two) - own[2] - generated
    assert shared == set(three) - own[3] - generated
    assert {p.name for p in (*native.INSTANCE_UNITS, *native.INSTANCE_HEADERS, *native.SHARED_HEADERS,
                             *native.KERNEL, *native.JACOBIAN)} == shared
    assert [name for name in shared if two[name] != three[name]] == []
    assert own[2] <= set(two) and own[3] <= set(three) and not (own[3] & set(two)) and not (own[2] & set(three))
    assert re.fullmatch(r"[0-9a-f-]{36}", token2) and token3.startswith("{") and token3[1:-1] != token2
    for version, files in ((2, two), (3, three)):   # the token the C layer checks is the one returned
        assert f'#define INSTANTIATION_TOKEN "{token2 if version == 2 else token3}"'.encode() in files[native.CONFIG]


def test_the_translation_units_are_the_front_then_the_same_rest():
    two, three = native.source_files(2), native.source_files(3)
    assert (two[0], three[0]) == (native.FMI2.front.name, native.FMI3.front.name) and two[1:] == three[1:]
    assert set(native.hand_written(3)) <= set(native.WARNINGS) and native.WARNINGS[three[0]] == native.STRICT


def test_the_command_takes_the_version_and_refuses_another(capsys):
    assert native.main(["--fmi", "4"]) == 2
    assert "FMI version '4'" in capsys.readouterr().err
    assert native.main(["--fmi"]) == 2 and native.main(["--out", "x", "extra"]) == 2
    assert "usage: python -m shearer_host.native [--fmi 2|3] [--out DIR]" in capsys.readouterr().err


def test_the_fmi2_entry_is_written_once_for_the_native_front_and_the_shim():
    """fmi2GetTypesPlatform, fmi2GetVersion and fmi2SetDebugLogging are defined in fmi2_entry.h alone,
    and both FMI 2.0 fronts take them from it (docs/architecture.md)."""
    sources = [*native.NATIVE_SRC.parent.glob("*/*.[ch]")]
    for function in ("fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2SetDebugLogging"):
        defined = [p.name for p in sources if re.search(rf"FMI2_Export[^;{{]*\b{function}\([^;]*\)\s*\{{",
                                                         p.read_text())]
        assert defined == ["fmi2_entry.h"], function
    for front in (native.FMI2.front, native.NATIVE_SRC.parent / "shim" / "fmi2_shim.c"):
        assert re.search(r'#define FMI2_ENTRY_FUNCTIONS\n#include "fmi2_entry.h"', front.read_text()), front.name


STATUS_FUNCTIONS = ("fmi2GetStatus", "fmi2GetRealStatus", "fmi2GetIntegerStatus", "fmi2GetBooleanStatus",
                    "fmi2GetStringStatus")


def test_the_fmi2_status_queries_are_written_once_for_the_native_front_and_the_shim():
    """The five status queries are made in fmi2_status_queries.h alone (FMI2_STATUS_FUNCTION, one line
    each), defined in no front, and both FMI 2.0 fronts take them from it (docs/architecture.md)."""
    sources = [*native.NATIVE_SRC.parent.glob("*/*.[ch]")]
    header = (native.NATIVE_SRC / "fmi2_status_queries.h").read_text()
    for function in STATUS_FUNCTIONS:
        assert re.search(rf"^FMI2_STATUS_FUNCTION\({function}, fmi2\w+, QUERY_[A-Z]+\)$", header, re.M), function
        defined = [p.name for p in sources if re.search(rf"FMI2_Export[^;{{]*\b{function}\(", p.read_text())]
        assert defined == [], function
    for front in (native.FMI2.front, native.NATIVE_SRC.parent / "shim" / "fmi2_shim.c"):
        assert re.search(r'#define FMI2_STATUS_FUNCTIONS\n#include "fmi2_status_queries.h"', front.read_text()), \
            front.name
