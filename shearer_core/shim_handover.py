"""What a pythonfmu slave hands the C shim in front of pythonfmu (fmu_src/shim/fmi2_shim.c): one
table for both sides. shearer_host.shim writes it as C (shim_slave.h: the ShimSlave struct, the
callback typedefs, READ_*, SHIM_LOG_QUEUED, SHIM_SLAVE_VERSION); the glue
(fmu_src/shearer_fmi_glue/shim.py) reads it as its ctypes structure and constants. Neither side
restates the layout, so a reordered or retyped field moves both.

The hand-over: the slave's buffer of Real values (indexed by value reference), which reads the
buffer answers (READ_* per value reference), the flag that says the outputs in it are current,
and one callback per fmi_* method the slave class defines (NULL: none). Each callback returns
an fmi2Status, or'ed with LOG_QUEUED when the slave queued log messages, and for fmi2Error
writes why into (why, why_size).

Data only (stdlib): this module runs inside the FMU, bundled with the glue.
"""
from __future__ import annotations

import zlib

# readable[vr]: which fmi2GetReal reads the shim answers from the buffer
READ = {"READ_NO": 0, "READ_ALWAYS": 1, "READ_FRESH": 2}
LOG_QUEUED = 0x10   # or'ed into a callback's status: the slave queued log messages

# A kind: (C type, ctypes type); "*" after a ctypes name is a pointer to it.
KINDS = {
    "uint32": ("uint32_t", "c_uint32"),
    "size": ("size_t", "c_size_t"),
    "status": ("int", "c_int"),
    "values": ("const double *", "c_void_p"),           # addresses the glue keeps alive
    "readable": ("const unsigned char *", "c_void_p"),
    "flag": ("const int *", "c_void_p"),
    "vrs_in": ("const fmi2ValueReference *", "c_uint*"),
    "orders_in": ("const fmi2Integer *", "c_int*"),
    "reals_in": ("const fmi2Real *", "c_double*"),
    "reals_out": ("fmi2Real *", "c_double*"),
    "text_out": ("char *", "c_void_p"),
}

# The callbacks: name -> (C typedef, its parameters (name, kind)); each returns a "status".
CALLBACKS = {
    "set_input_derivatives": ("ShimSetInputDerivatives", (
        ("vr", "vrs_in"), ("nvr", "size"), ("order", "orders_in"), ("value", "reals_in"),
        ("why", "text_out"), ("why_size", "size"))),
    "get_output_derivatives": ("ShimGetOutputDerivatives", (
        ("vr", "vrs_in"), ("nvr", "size"), ("order", "orders_in"), ("value", "reals_out"),
        ("why", "text_out"), ("why_size", "size"))),
    "get_directional_derivative": ("ShimGetDirectionalDerivative", (
        ("unknown", "vrs_in"), ("n_unknown", "size"), ("known", "vrs_in"), ("n_known", "size"),
        ("seed", "reals_in"), ("sensitivity", "reals_out"), ("why", "text_out"), ("why_size", "size"))),
}

# ShimSlave's fields in memory order: (name, kind or a CALLBACKS name, what it holds).
FIELDS = (
    ("version", "uint32", "SHIM_SLAVE_VERSION: a glue of another layout is refused"),
    ("size", "uint32", "sizeof(ShimSlave)"),
    ("n_values", "size", "value references 0 .. n_values - 1"),
    ("real", "values", "the slave's Real values, indexed by value reference"),
    ("readable", "readable", "READ_* per value reference: which reads the buffer answers"),
    ("fresh", "flag", "nonzero while the READ_FRESH slots (outputs) are current"),
    ("set_input_derivatives", "set_input_derivatives", "NULL: the slave defines no fmi_set_input_derivatives"),
    ("get_output_derivatives", "get_output_derivatives", "NULL: no fmi_get_output_derivatives"),
    ("get_directional_derivative", "get_directional_derivative", "NULL: no fmi_get_directional_derivative"),
)


def version(fields=FIELDS, callbacks=CALLBACKS) -> int:
    """SHIM_SLAVE_VERSION: a digest of the layout (CRC-32 of the fields' and callbacks' names and
    kinds, below 2**31), so a shim and a glue of different layouts refuse each other."""
    layout = repr([(name, kind) for name, kind, _ in fields]) + repr(sorted(callbacks.items()))
    return zlib.crc32(layout.encode()) & 0x7FFFFFFF
