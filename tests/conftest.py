"""Shared fixtures: FMUs are built once per session into a temporary folder."""
import pytest


@pytest.fixture(scope="session")
def coal_shearer_fmu(tmp_path_factory):
    from shearer_host.build import build
    return build("CoalShearer", tmp_path_factory.mktemp("fmus"))
