"""The linux64 (and win64) shim: fast reads and what pythonfmu lacks (attach_shim)."""
from __future__ import annotations

import ctypes
import os
import sys
import weakref
from pathlib import Path

from shearer_core import shim_handover

from .table import Table
from .threads import keep_thread_state

# While pythonfmu makes a slave (fmi2Instantiate, fmi2Reset), the shim in front of it
# (fmu_src/shim/fmi2_shim.c) waits on that thread for shearer_shim_attach: the slave's
# buffer of Real values, which reads the buffer may answer (Table.readable) and the
# _fresh flag, plus one ctypes callback per fmi_* method the slave class defines:
#   fmi_set_input_derivatives(self, vrs, orders, values) -> None
#   fmi_get_output_derivatives(self, vrs, orders) -> list of floats
#   fmi_get_directional_derivative(self, unknowns, knowns, seed) -> list of floats
# A ValueError they raise is a refusal: the call returns fmi2Error and its message is
# logged; anything else escaping is fmi2Error too, logged with its type. The shim is the
# FMU's binaries/linux64/<model>.so (win64: <model>.dll), already loaded by the host:
# dlopen of that path with RTLD_NOLOAD (Windows: GetModuleHandle, then LoadLibrary) is the
# same library, and opens nothing where there is none (a host that loaded pythonfmu's
# library itself): the slave then answers all reads.
FAST_READS_VARIABLE = "SHEARER_FMU_FAST_READS"   # "0": every fmi2GetReal through pythonfmu
# The layout and constants are shearer_core.shim_handover's table, the shim's shim_slave.h too.
_LOG_QUEUED, _OK, _ERROR = shim_handover.LOG_QUEUED, 0, 3
_CALLS = {   # ShimSlave's callback field -> the call of the slave's fmi_<field> method
    "set_input_derivatives":
        lambda slave, vr, n, order, value: slave.fmi_set_input_derivatives(vr[:n], order[:n], value[:n]),
    "get_output_derivatives":
        lambda slave, vr, n, order, value: _write_reals(
            value, n, slave.fmi_get_output_derivatives(vr[:n], order[:n]), "fmi_get_output_derivatives"),
    "get_directional_derivative":
        lambda slave, unknown, n_unknown, known, n_known, seed, out: _write_reals(
            out, n_unknown, slave.fmi_get_directional_derivative(unknown[:n_unknown], known[:n_known],
                                                                 seed[:n_known]),
            "fmi_get_directional_derivative"),
}


def _ctype(kind: str):
    """A shim_handover kind as its ctypes type ("name*": a pointer to ctypes.name)."""
    name = shim_handover.KINDS[kind][1]
    return ctypes.POINTER(getattr(ctypes, name[:-1])) if name.endswith("*") else getattr(ctypes, name)


def handover_structure(fields=shim_handover.FIELDS, callbacks=shim_handover.CALLBACKS):
    """(fmi2_shim.c's ShimSlave as a ctypes structure, {callback field: its ctypes prototype},
    SHIM_SLAVE_VERSION), all from the one table; fields by name, in the table's order."""
    prototypes = {name: ctypes.CFUNCTYPE(ctypes.c_int, *(_ctype(kind) for _, kind in parameters))
                  for name, (_, parameters) in callbacks.items()}
    structure = type("ShimSlave", (ctypes.Structure,), {
        "_fields_": [(name, prototypes[kind] if kind in callbacks else _ctype(kind)) for name, kind, _ in fields]})
    return structure, prototypes, shim_handover.version(fields, callbacks)


_ShimSlave, _PROTOTYPES, _SHIM_SLAVE_VERSION = handover_structure()


def attach_shim(slave, table: Table) -> bool:
    """Hand the slave's buffer and its fmi_* methods to the linux64 shim (called by attach,
    while the shim instantiates or resets); True if the shim took them. Never raises:
    without the shim every read goes through pythonfmu and the derivative calls are refused."""
    try:
        library = _shim_library(slave)
        if library is None:
            return False
        readable = ctypes.create_string_buffer(table.readable, len(table.readable))
        handed = _ShimSlave(version=_SHIM_SLAVE_VERSION, size=ctypes.sizeof(_ShimSlave),
                            n_values=len(table.variables))
        if os.environ.get(FAST_READS_VARIABLE, "").strip() != "0":
            handed.real, handed.fresh = ctypes.addressof(slave._real), ctypes.addressof(slave._fresh)
            handed.readable = ctypes.addressof(readable)
        owner = weakref.ref(slave)   # no cycle: pythonfmu's drop of the slave frees it at once
        for name, call in _CALLS.items():
            if callable(getattr(type(slave), f"fmi_{name}", None)):
                setattr(handed, name, _PROTOTYPES[name](_callback(owner, call)))
        slave._shim = (handed, readable)   # the shim reads these as long as this slave is its
        return library.shearer_shim_attach(ctypes.byref(handed)) == 1
    except Exception:
        return False


def _shim_library(slave):
    """The shim in front of this slave's pythonfmu library, if this process loaded it
    (never loading anything itself): binaries/linux64/<model>.so or binaries/win64/<model>.dll."""
    if sys.maxsize <= 2 ** 32 or not slave.resources:
        return None
    binaries, model = Path(slave.resources).parent / "binaries", type(slave).__name__
    try:
        if sys.platform.startswith("linux"):
            return ctypes.CDLL(str(binaries / "linux64" / f"{model}.so"),
                               mode=os.RTLD_NOLOAD | os.RTLD_NOW | os.RTLD_LOCAL)
        if sys.platform == "win32":   # LoadLibrary of a loaded module's path is that module
            path = str(binaries / "win64" / f"{model}.dll")
            kernel32 = ctypes.WinDLL("kernel32")
            kernel32.GetModuleHandleW.restype, kernel32.GetModuleHandleW.argtypes = ctypes.c_void_p, [ctypes.c_wchar_p]
            return ctypes.CDLL(path) if kernel32.GetModuleHandleW(path) else None
    except OSError:
        pass
    return None


def _callback(owner, call):
    """The body of one ctypes callback: call(slave, *arguments), never raising (an exception
    escaping a ctypes callback would be printed and read as fmi2OK). Returns fmi2OK, or
    fmi2Error with why written into the shim's text buffer; | _LOG_QUEUED when the slave
    has log messages queued, which the shim then sends within the same call."""
    def callback(*arguments):
        *arguments, why, why_size = arguments
        slave, status = owner(), _OK
        try:
            keep_thread_state()
            if slave is None:
                raise RuntimeError("the instance is gone")
            call(slave, *arguments)
        except ValueError as error:   # the slave's refusal: its message names the variable
            status, text = _ERROR, str(error)
        except BaseException as error:
            status, text = _ERROR, f"{type(error).__name__}: {error}"
        try:
            if status != _OK and why and why_size:
                data = text.encode("utf-8", "replace")[:why_size - 1]
                ctypes.memmove(why, data, len(data))
                ctypes.memset(why + len(data), 0, 1)
            queued = slave is not None and bool(getattr(slave, "log_queue", None))
        except BaseException:
            queued = False
        return status | (_LOG_QUEUED if queued else 0)
    return callback


def _write_reals(out, n, values, method):
    """Write a method's answer (n numbers) into the shim's array."""
    values = [float(value) for value in values]
    if len(values) != n:
        raise RuntimeError(f"{method} returned {len(values)} values for {n} variables")
    for i, value in enumerate(values):
        out[i] = value
