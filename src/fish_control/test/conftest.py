"""Fixtures of the fish_control tests."""

import pytest

from control_helpers import NodeHarness


@pytest.fixture
def harness(ros, domain_id):
    """Yield a :class:`control_helpers.NodeHarness` on the test's domain, closed after it."""
    node_harness = NodeHarness(domain_id)
    try:
        yield node_harness
    finally:
        node_harness.close()
