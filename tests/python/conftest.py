"""Shared by every test module here."""

import pytest

import ros_peers as rp


@pytest.fixture(autouse=True)
def no_node_outlives_its_test():
    """A test that fails before stopping its node would leave it publishing on the domain
    the next tests listen on (one failed parameter call once failed two later tests that
    received its samples): stop whatever is left."""
    yield
    rp.stop_all()
