"""Work around a use-after-free at process exit in pythonfmu 0.7's Linux binary.

pythonfmu-export keeps its interpreter guard in a namespace-scope
`std::shared_ptr<PyState>` and also resets it from a library destructor,
`finalizePythonInterpreter()`. The library has STB_GNU_UNIQUE symbols, so
glibc never unloads it on dlclose: both run only at process exit, the
shared_ptr's static destructor first. The library destructor then
decrements the freed control block and may delete PyState a second time.
In a Python host (fmpy, libcosimpy, ecospy) that has freed its instances
this aborts the process at exit ("corrupted double-linked list", rc 134)
after the results are written, depending on the heap layout (always, here,
once numba has compiled inside the FMU).

The static destructor alone already releases PyState correctly, so the
library destructor is redundant at exit. `patch_fmu`, run by every build,
makes it return at once: one byte, written after checking that the function
starts exactly as in pythonfmu 0.7.0 (endbr64; push %rbp). Anything else is
left untouched and reported.
"""
from __future__ import annotations

import struct
from pathlib import Path

SYMBOL = b"finalizePythonInterpreter"
_PROLOGUE = bytes.fromhex("f30f1efa55")   # endbr64; push %rbp
_RET = b"\xc3"


def _symbol_file_offset(data: bytes, name: bytes) -> int | None:
    """File offset of a defined dynamic symbol in an ELF64 little-endian file."""
    if data[:4] != b"\x7fELF" or data[4] != 2 or data[5] != 1:
        return None
    e_phoff, e_shoff = struct.unpack_from("<QQ", data, 0x20)
    e_phentsize, e_phnum, e_shentsize, e_shnum = struct.unpack_from("<HHHH", data, 0x36)
    sections = [struct.unpack_from("<IIQQQQIIQQ", data, e_shoff + i * e_shentsize) for i in range(e_shnum)]
    dynsym = next((s for s in sections if s[1] == 11), None)          # SHT_DYNSYM
    if dynsym is None:
        return None
    strtab = sections[dynsym[6]]                                      # sh_link -> .dynstr
    for i in range(dynsym[5] // 24):
        st_name, st_info, _, st_shndx, st_value, _ = struct.unpack_from("<IBBHQQ", data, dynsym[4] + 24 * i)
        start = strtab[4] + st_name
        if st_shndx and data[start:data.index(b"\0", start)] == name:
            for j in range(e_phnum):
                p_type, _, p_offset, p_vaddr, _, p_filesz, _, _ = struct.unpack_from(
                    "<IIQQQQQQ", data, e_phoff + j * e_phentsize)
                if p_type == 1 and p_vaddr <= st_value < p_vaddr + p_filesz:   # PT_LOAD
                    return st_value - p_vaddr + p_offset
    return None


def patch_library(data: bytes) -> tuple:
    """(patched bytes, what was done) for one pythonfmu linux64 library."""
    data = bytearray(data)
    offset = _symbol_file_offset(bytes(data), SYMBOL)
    if offset is None:
        return bytes(data), f"no {SYMBOL.decode()} symbol, left as it is"
    head = bytes(data[offset:offset + len(_PROLOGUE)])
    if head == _PROLOGUE[:4] + _RET:
        return bytes(data), "already patched"
    if head != _PROLOGUE:
        return bytes(data), f"{SYMBOL.decode()} does not start as in pythonfmu 0.7.0, left as it is"
    data[offset + 4] = _RET[0]
    return bytes(data), f"{SYMBOL.decode()} made a no-op (pythonfmu 0.7 exit-time use-after-free)"


def patch_fmu(fmu: Path) -> list:
    """Patch the linux64 binaries inside a built FMU (rewrites the zip); returns notes."""
    import zipfile
    fmu = Path(fmu)
    with zipfile.ZipFile(fmu) as source:
        entries = [(info, source.read(info)) for info in source.infolist()]
    notes = []
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as target:
        for info, data in entries:
            if info.filename.startswith("binaries/linux64/") and info.filename.endswith(".so"):
                data, note = patch_library(data)
                notes.append(f"{info.filename}: {note}")
            target.writestr(info, data)
    return notes
