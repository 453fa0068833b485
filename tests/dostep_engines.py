"""Every doStep engine on this machine, by name (the tests that hold them to the same bits)."""
import importlib.util

from shearer_core import backend


def engines(c_engine) -> dict:
    """python and c (the `c_engine` fixture), and numba when it is installed."""
    found = {"python": backend.get("python"), "c": c_engine}
    if importlib.util.find_spec("numba"):
        found["numba"] = backend.get("numba")
    return found
