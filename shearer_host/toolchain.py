"""C for every desktop from PyPI alone: PyPI's `ziglang` (zig cc, clang with every
target's C library stubs) cross-compiles the FMUs' C on any machine, no MinGW needed.

    from shearer_host import toolchain
    toolchain.compile_library("x86_64-windows", [a.c, b.c], out / "X.dll",
                              include=[folder], exports=None)        # FMI2_Export marks the API
    toolchain.compile_library("x86_64-linux", [c], out / "y.so", exports=("f", "g"))

`TARGETS`: one `Target` per platform, keyed by its FMI 3.0 platform tuple, with its
FMI 2.0 folder (`fmi2`, None where FMI 2.0 defines none) and zig's target triple.
`FMI2_TARGETS`: the targets an FMI 2.0 FMU ships (linux64, win64, darwin64);
`Target.binary(model_identifier, fmi_version)`: the library's path inside an FMU.

`compile_library(target, sources, library, *, include=(), exports=None, source_flags=None)`
compiles each source to an object (CFLAGS, `source_flags[file name]` added: warnings)
and links them into the shared library `library`; returns the compilers' warnings
(also printed). What the library exports:
- `exports=None`: what the sources mark (`FMI2_Export`: dllexport on Windows, default
  visibility elsewhere); everything else is compiled with hidden visibility;
- `exports=(names...)`: at most those names, by the linker (ELF version script,
  PE .def file; zig's Mach-O linker ignores its exported-symbols list, so there
  the sources' own visibility marks decide: everything is compiled hidden).
Raises ToolchainUnavailable when neither zig nor (for the build machine's own
target) $CC is there, RuntimeError with the compiler's output when a command fails.

Which compiler: `zig cc -target <triple>` for every target; `CC=` selects a system
compiler instead, for the build machine's own target only (`native_target()`),
as `compiler(target)` says. Flags: shearer_core.compiled.IEEE_FLAGS (-O2,
-ffp-contract=off, never fast-math) everywhere, so every build rounds as Python does.
zig keeps what it built (each target's C runtime) in its global cache (~/.cache/zig,
or $ZIG_GLOBAL_CACHE_DIR): the first win64 link builds the MinGW runtime (minutes),
later ones take a fraction of a second.
"""
from __future__ import annotations

import importlib.util
import os
import platform as _platform
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

from shearer_core.compiled import IEEE_FLAGS

CFLAGS = IEEE_FLAGS
# The oldest systems the binaries load on: glibc 2.17 (RHEL/CentOS 7, manylinux2014), macOS 11
# (the first with arm64, the oldest zig supports); Windows: 10, or older with the Universal C Runtime.
GLIBC, MACOS = "2.17", "11.0"


class ToolchainUnavailable(RuntimeError):
    """No compiler for a target: zig (PyPI's ziglang) is not installed and $CC does not apply."""


@dataclass(frozen=True)
class Target:
    name: str           # the FMI 3.0 platform tuple: binaries/<name>/ in an FMI 3.0 FMU
    fmi2: str | None    # the FMI 2.0 folder: binaries/<fmi2>/ (None: FMI 2.0 defines none)
    zig: str            # zig's -target
    system: str         # linux, windows, darwin
    machine: str        # x86_64, aarch64

    @property
    def suffix(self) -> str:
        return {"linux": ".so", "windows": ".dll", "darwin": ".dylib"}[self.system]

    def binary(self, model_identifier: str, fmi_version: int = 2) -> str:
        """Where an FMU of that FMI version keeps this target's library: binaries/<folder>/<id><suffix>."""
        folder = self.fmi2 if fmi_version == 2 else self.name
        if folder is None:
            raise ValueError(f"{self.name}: FMI 2.0 defines no binaries/ folder for it")
        return f"binaries/{folder}/{model_identifier}{self.suffix}"


TARGETS = {t.name: t for t in (
    Target("x86_64-linux", "linux64", f"x86_64-linux-gnu.{GLIBC}", "linux", "x86_64"),
    Target("x86_64-windows", "win64", "x86_64-windows-gnu", "windows", "x86_64"),
    Target("x86_64-darwin", "darwin64", f"x86_64-macos.{MACOS}", "darwin", "x86_64"),
    Target("aarch64-darwin", None, f"aarch64-macos.{MACOS}", "darwin", "aarch64"),
    Target("aarch64-linux", None, f"aarch64-linux-gnu.{GLIBC}", "linux", "aarch64"),
)}
FMI2_TARGETS = tuple(t for t in TARGETS.values() if t.fmi2)


def target(name) -> Target:
    """The Target of an FMI 3.0 tuple or an FMI 2.0 folder name (or a Target itself)."""
    if isinstance(name, Target):
        return name
    for t in TARGETS.values():
        if name in (t.name, t.fmi2):
            return t
    raise KeyError(f"unknown target {name!r}; known: {', '.join(TARGETS)} (FMI 2.0: "
                   f"{', '.join(t.fmi2 for t in FMI2_TARGETS)})")


def native_target() -> Target | None:
    """The target this machine runs (None on a platform not in TARGETS)."""
    system = {"linux": "linux", "win32": "windows", "darwin": "darwin"}.get(sys.platform)
    machine = {"amd64": "x86_64", "x86_64": "x86_64", "arm64": "aarch64", "aarch64": "aarch64"}.get(
        _platform.machine().lower())
    if sys.maxsize <= 2 ** 32 or system is None or machine is None:
        return None
    return TARGETS.get(f"{machine}-{system}")


def zig() -> Path | None:
    """The zig executable of the installed ziglang wheel, or None."""
    spec = importlib.util.find_spec("ziglang")
    if spec is None or not spec.submodule_search_locations:
        return None
    for folder in spec.submodule_search_locations:
        for name in ("zig", "zig.exe"):
            if (Path(folder) / name).is_file():
                return Path(folder) / name
    return None


def compiler(name) -> list:
    """The command that compiles C for a target: $CC for the machine's own target when
    CC is set, else `zig cc -target <triple>`."""
    t = target(name)
    if os.environ.get("CC") and t == native_target():
        found = shutil.which(os.environ["CC"])
        if found is None:
            raise ToolchainUnavailable(f"CC={os.environ['CC']!r} is not an executable on PATH")
        return [found]
    executable = zig()
    if executable is None:
        raise ToolchainUnavailable(f"no compiler for {t.name}: install PyPI's ziglang "
                                   f"(pip install -e '.[dev]'), or set CC for this machine's own target")
    return [str(executable), "cc", "-target", t.zig]


def available(name) -> bool:
    try:
        compiler(name)
    except ToolchainUnavailable:
        return False
    return True


def _export_flags(t: Target, exports, folder: Path) -> list:
    """Linker inputs that export exactly `exports` (C names) from a shared library."""
    if t.system == "windows":
        (folder / "exports.def").write_text("EXPORTS\n" + "".join(f"    {n}\n" for n in exports))
        return [str(folder / "exports.def")]
    if t.system == "darwin":   # Mach-O C symbols carry a leading underscore
        (folder / "exports.txt").write_text("".join(f"_{n}\n" for n in exports))
        return [f"-Wl,-exported_symbols_list,{folder / 'exports.txt'}"]
    (folder / "exports.map").write_text("{ global: " + " ".join(f"{n};" for n in exports) + " local: *; };\n")
    return [f"-Wl,--version-script={folder / 'exports.map'}"]


def _run(command, cwd) -> str:
    done = subprocess.run(command, capture_output=True, text=True, cwd=cwd)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} failed:\n{done.stderr[-4000:]}")
    return done.stderr


def compile_library(name, sources, library, *, include=(), exports=None, source_flags=None, libraries=()) -> str:
    """Compile `sources` (C files) into the shared library `library` for target `name`;
    returns the compilers' warnings (also printed: shown, never hidden). See the module
    docstring for `exports` and `source_flags`; `libraries`: more to link (e.g. "dl")."""
    t, library = target(name), Path(library)
    cc = compiler(t)
    pic = [] if t.system == "windows" else ["-fPIC"]
    # hidden always: zig's Mach-O linker ignores an exported-symbols list, so even with
    # `exports` the sources must mark what they export (as _dostep.h's SHEARER_DOSTEP_API does)
    hidden = ["-fvisibility=hidden"]
    includes = [f"-I{folder}" for folder in include]
    library.parent.mkdir(parents=True, exist_ok=True)
    warnings = ""
    # in a folder of its own: the linker leaves an import library and a .pdb beside a DLL
    with tempfile.TemporaryDirectory(prefix="shearer_toolchain_") as tmp:
        objects = []
        for source in map(Path, sources):
            objects.append(str(Path(tmp) / f"{source.name}.o"))
            flags = (source_flags or {}).get(source.name, ())
            warnings += _run([*cc, *CFLAGS, *pic, *hidden, *flags, *includes, "-c", str(source),
                              "-o", objects[-1]], tmp)
        export = [] if exports is None else _export_flags(t, exports, Path(tmp))
        linked = Path(tmp) / library.name
        libm = [] if t.system == "windows" else ["-lm"]   # the MinGW runtime holds the maths
        # ELF: never unloaded, so a live-instance registry outlasts a host's dlclose (ecos reloads)
        nodelete = ["-Wl,-z,nodelete"] if t.system == "linux" else []
        warnings += _run([*cc, "-shared", *pic, *objects, *export, *nodelete, "-o", str(linked), *libm,
                          *(f"-l{name}" for name in libraries)], tmp)
        shutil.copyfile(linked, library)
    if warnings.strip():
        print(warnings, file=sys.stderr)
    return warnings
