"""Fixtures the core tests share."""
import pytest

from shearer_core import compiled


@pytest.fixture(scope="module")
def c_engine(tmp_path_factory):
    """The generated doStep C, compiled for this machine with the system's compiler and loaded."""
    if compiled.compiler() is None:
        pytest.skip("no C compiler (cc, gcc or clang, or $CC): the compiled doStep is not tested")
    return compiled.load(compiled.build(tmp_path_factory.mktemp("dostep")))
