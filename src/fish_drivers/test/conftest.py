"""Fixtures of the fish_drivers tests."""

import pytest

from graph_helpers import graph_probe, process_group


@pytest.fixture
def graph(ros, env, domain_id, tmp_path):
    """Yield ``(process group, probe)`` of the test's graph, logs in ``tmp_path / "logs"``."""
    with process_group(env, tmp_path / "logs") as group, graph_probe(domain_id) as probe:
        yield group, probe
