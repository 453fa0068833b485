"""What binds a slave class and instance to the glue: the `slave` decorator, attach, identity."""
from __future__ import annotations

import ctypes

from . import access
from .shim import attach_shim
from .states import state_from_bytes, state_to_bytes
from .table import Table
from .threads import keep_thread_state

try:   # written into each FMU's bundle by shearer_host.build: the version, baked in at build time
    from shearer_build_info import TOOL_VERSION
except ImportError:   # fmu_src's own sources, imported without a build (tests call the slaves directly)
    TOOL_VERSION = "unbuilt"
# The build renames every bundled module <name>_<digest of the bundled sources> (shearer_host.build);
# the digest is the package's, this module being <package>.binding.
_NAME = "shearer_fmi_glue"
_PACKAGE = __name__.partition(".")[0]
SOURCES_DIGEST = _PACKAGE[len(_NAME) + 1:] if _PACKAGE.startswith(f"{_NAME}_") else "unbuilt"


def slave(cls):
    """Class decorator for every slave of the project: its get_real, set_real, ...
    (pythonfmu calls these with lists of value references) read and write through
    the table, and its FMU states (plain data, of the shape its `_state_schema()`
    gives) are serialized by state_to_bytes and state_from_bytes. The class line
    stays `class X(Fmi2Slave):`, which pythonfmu's binary looks for, so this is no
    base class."""
    for name in ("get_real", "set_real", "get_boolean", "set_boolean", "get_string", "set_string",
                 "get_integer", "set_integer"):
        setattr(cls, name, getattr(access, name))
    cls._stale = property(access.is_stale, access.set_stale)
    if "_update_provisional" not in cls.__dict__:
        cls._update_provisional = access.no_provisional   # outputs stay as they are until initialization
    cls._fmu_state_to_bytes = classmethod(state_to_bytes)
    cls._fmu_state_from_bytes = classmethod(state_from_bytes)
    return cls


def attach(slave, table: Table):
    """Give the slave its table and its buffer of start values: a ctypes array of
    doubles indexed by value reference (so a compiled doStep can work on views of it)."""
    keep_thread_state()
    start, slave._other = table.start_values()
    slave._real = (ctypes.c_double * len(start))(*start)
    slave._fresh = ctypes.c_int(0)
    slave._table, slave._fixed, slave._stale = table, False, True
    slave._reals = table.typed["Real"]
    slave._read_ok = slave._write_ok = slave._read_span = None
    slave._rated = {}   # {vr: slot} of the inputs with derivatives set (attach_derivatives)
    instances = type(slave).__dict__.get("_instances")
    if instances is not None:   # a class of its own (one_class_per_instance)
        instances.add(slave)
    attach_shim(slave, table)
    slave.log(identity(table.fmu_name))


def identity(fmu_name) -> str:
    """The instance's first log line: which build of which FMU (as the native FMUs say theirs)."""
    return f"{fmu_name} {TOOL_VERSION}, sources {SOURCES_DIGEST}: pythonfmu FMU"
