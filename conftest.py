"""Fixtures shared by every test of the workspace."""

import atexit
import os
import shutil
import tempfile

import pytest

from graph_helpers import graph_env, next_domain_id, ros_available
from node_harness import NodeHarness

# JAX's persistent compilation cache (fish_sim.core.xla_cache) of this test session and of
# every process it starts: a folder of its own, never the user's, removed at the end. A test
# that needs its own folder sets FISH_JAX_CACHE for a process it starts.
_JAX_CACHE = tempfile.mkdtemp(prefix="fish_test_jax_")
os.environ["FISH_JAX_CACHE"] = _JAX_CACHE
atexit.register(shutil.rmtree, _JAX_CACHE, ignore_errors=True)


@pytest.fixture(scope="session")
def ros():
    """Require the built workspace; a skip outside it, a failure under ``make test``."""
    if not ros_available():
        if os.environ.get("FISH_REQUIRE_ROS") == "1":
            pytest.fail("rclpy or the colcon install is not usable; run `make build`")
        pytest.skip("needs the colcon-built workspace (source env.sh)")


@pytest.fixture
def domain_id(ros):
    """Return a ROS domain id of the test's own."""
    return next_domain_id()


@pytest.fixture
def env(domain_id, tmp_path):
    """Return the environment for the test's processes (own domain, loopback, tmp ROS_HOME)."""
    return graph_env(domain_id, tmp_path / "ros_home")


@pytest.fixture
def harness(ros, domain_id):
    """Yield a :class:`node_harness.NodeHarness` on the test's domain, closed after it."""
    node_harness = NodeHarness(domain_id)
    try:
        yield node_harness
    finally:
        node_harness.close()
