"""Hands a ShimSlave built by the glue (shearer_fmi_glue.handover_structure) for a given order of
shearer_core.shim_handover.FIELDS to a C reader (shim_slave_reader.c compiled with that order's
shim_slave.h) and prints, as JSON, what the reader read (tests/fmu/test_shim_handover.py).

    python shim_handover_probe.py READER.so|- FIELD...     # "-": the glue's constants only
"""
import ctypes
import json
import sys
from pathlib import Path

from shearer_core import shim_handover

FMU_SRC = Path(__file__).resolve().parents[2] / "fmu_src"   # the glue package's parent


def main(library, names):
    sys.path.insert(0, str(FMU_SRC))
    from shearer_fmi_glue import shim as glue, table
    by_name = {field[0]: field for field in shim_handover.FIELDS}
    fields = tuple(by_name[name] for name in names)
    structure, prototypes, version = glue.handover_structure(fields)
    if library == "-":
        return {"read": [table._READ_NO, table._READ_ALWAYS, table._READ_FRESH], "log_queued": glue._LOG_QUEUED,
                "version": glue._SHIM_SLAVE_VERSION}
    real = (ctypes.c_double * 3)(1.5, 2.5, 3.5)
    readable = ctypes.create_string_buffer(bytes([0, 2, 1]) + bytes(13))   # 16 bytes: a swapped read stays inside
    fresh = ctypes.c_int(7)
    seen = {}

    def set_input(vr, n, order, value, why, why_size):
        seen["set"] = [vr[:n], order[:n], value[:n]]
        return 1

    def get_output(vr, n, order, value, why, why_size):
        value[0], value[1] = 11.0, 12.0
        return 2

    def directional(unknown, n_unknown, known, n_known, seed, out, why, why_size):
        out[0], out[1] = 3 * seed[0], 4 * seed[0]
        return 0

    calls = {"set_input_derivatives": set_input, "get_output_derivatives": get_output,
             "get_directional_derivative": directional}
    handed = structure(version=version, size=ctypes.sizeof(structure), n_values=3, real=ctypes.addressof(real),
                       readable=ctypes.addressof(readable), fresh=ctypes.addressof(fresh),
                       **{name: prototypes[name](call) for name, call in calls.items()})
    reader = ctypes.CDLL(library)
    reader.read_slave.restype = ctypes.c_int
    reader.read_slave.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_double)]
    out = (ctypes.c_double * 13)()
    size = reader.read_slave(ctypes.byref(handed), out)
    return {"fields": [name for name, _ in structure._fields_], "size": size, "glue_size": ctypes.sizeof(structure),
            "version": version, "out": list(out), "set": seen.get("set")}


if __name__ == "__main__":
    print(json.dumps(main(sys.argv[1], sys.argv[2:])))
