"""pytest fixtures for the jointlimits-server integration tests."""

import pytest

import jlserver


@pytest.fixture
def data_dir(tmp_path):
    d = tmp_path / "data"
    return d


@pytest.fixture
def server(data_dir):
    """A running server on a fresh, empty data directory."""
    s = jlserver.ServerProcess(data_dir).start()
    yield s
    s.kill()


@pytest.fixture
def make_server(tmp_path):
    """Factory: make_server(data_dir=None, **kwargs) -> started server."""
    started = []

    def make(data_dir=None, start=True, **kwargs):
        s = jlserver.ServerProcess(data_dir or (tmp_path / "data"), **kwargs)
        started.append(s)
        return s.start() if start else s

    yield make
    for s in started:
        s.kill()
