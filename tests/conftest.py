"""Shared fixtures: FMUs are built once per session into a temporary folder."""
import pytest

from fmu_tools import ShearerFmu


@pytest.fixture(scope="session")
def coal_shearer_fmu(tmp_path_factory):
    from shearer_host.build import build
    return build("CoalShearer", tmp_path_factory.mktemp("fmus"))


@pytest.fixture(scope="session")
def native_shearer_fmu(tmp_path_factory):
    """build/native/CoalShearer.fmu's twin: the C FMI layer over the generated doStep."""
    from shearer_host import toolchain
    from shearer_host.native import build
    if not all(toolchain.available(t) for t in toolchain.FMI2_TARGETS):
        pytest.skip("no zig (PyPI's ziglang, in .[test]): the native FMU's binaries cannot be built")
    return build(tmp_path_factory.mktemp("native"))


@pytest.fixture(scope="session")
def native_fmi3_fmu(tmp_path_factory):
    """build/native/fmi3/CoalShearer.fmu's twin: the FMI 3.0 front over the same instance code."""
    from shearer_host import native, toolchain
    if not all(toolchain.available(t) for t in native.FMI3.targets):
        pytest.skip("no zig (PyPI's ziglang, in .[test]): the FMI 3.0 FMU's binaries cannot be built")
    return native.build(tmp_path_factory.mktemp("native_fmi3"), fmi=3)


@pytest.fixture(scope="session")
def cutting_load_fmu(tmp_path_factory):
    from shearer_host.build import build
    return build("CuttingLoad", tmp_path_factory.mktemp("cutting_load"))


@pytest.fixture(scope="session")
def cylinder_fmu(tmp_path_factory):
    from shearer_host.build import build
    return build("HydraulicCylinder", tmp_path_factory.mktemp("cylinder"))


@pytest.fixture(params=["pythonfmu", "native"])
def shearer(request):
    """Each CoalShearer build in turn, as a fmu_tools.ShearerFmu."""
    fixture = {"pythonfmu": "coal_shearer_fmu", "native": "native_shearer_fmu"}[request.param]
    return ShearerFmu(request.param, request.getfixturevalue(fixture))


def pytest_configure(config):
    # system_tools.require_tool: .ci/run installs valgrind after `make test`, then runs -m valgrind
    config.addinivalue_line("markers", "valgrind: memory tests under valgrind (skip without it, unless "
                                       "SHEARER_REQUIRE_TOOLS=valgrind; .ci/run installs it and runs them)")
    config.addinivalue_line("markers", "slow_snippets: the doc snippets that run a minute or more each "
                                       "(tests/test_doc_snippets.py: the paper's studies through the FMU, "
                                       "make paper); make test leaves them out, .ci/run runs them")
    config.addinivalue_line("markers", "tsan: a C host and the native FMU built with -fsanitize=thread "
                                       "(.ci/run runs them again among its extra checks)")
