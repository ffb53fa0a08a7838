"""A waypoint mission through the real lockstep graph: exact, and the headless run's.

The USBL driver (its emulated system fed the simulator's truth), the estimator and the path
follower join the lockstep loop: the estimator takes the compass, the depth and the fixes
in stamp order behind the three drivers' progress (a fix at the first progress of its
driver after it, its arrival), the path follower acts on a gait-cycle boundary once the
estimator's progress covers it, and the controllers take its setpoints stamped by its
progress (src/fish_control/CONTROL.md, "Where the fish is"). So the run is the headless
one, sample for sample, and two runs record the same data.
"""

from collections import defaultdict

import numpy as np
import pytest

from graph_helpers import WORKSPACE

pytestmark = pytest.mark.slow

SCENARIO = WORKSPACE / "src/fish_bringup/scenarios/square.yaml"
DURATION = 40.0  # the first waypoint is reached at about 31 s
WALL_CLOCK_TOPICS = {"/diagnostics", "/rosout", "/parameter_events"}
# The estimator's progress is the least of its three senders' and moves in steps that
# depend on which is heard first (9.30 -> 9.34 s, or 9.30 -> 9.32 -> 9.34 s): a
# synchronisation signal whose timing is not data; every estimate it covers is the same.
ARRIVAL_ORDER_TOPICS = {"/estimator/lockstep_progress"}
# Two senders (the simulator's links, the estimator's map -> odom -> base_link) share /tf: the
# recording interleaves them as they arrive, so each run's messages are compared as a set.
SHARED_TOPICS = {"/tf"}


@pytest.fixture(scope="module")
def runs(ros, tmp_path_factory):
    from fish_bringup.graph.supervisor import run_through_graph
    from fish_bringup.scenario import load_scenario
    from graph_helpers import next_domain_id

    scenario = load_scenario(SCENARIO, overrides=[f"duration={DURATION}"])
    return [
        run_through_graph(scenario, tmp_path_factory.mktemp(name), domain_id=next_domain_id())
        for name in ("first", "second")
    ]


@pytest.fixture(scope="module")
def headless():
    from fish_bringup.headless.runner import run_scenario
    from fish_bringup.results.metrics import summarize
    from fish_bringup.scenario import load_scenario

    result = run_scenario(load_scenario(SCENARIO, overrides=[f"duration={DURATION}"]))
    return result.trajectory, summarize(result)


def test_the_graph_runs_the_navigation_nodes_in_the_loop(runs):
    from fish_bringup.bag import read_messages

    run = runs[0]
    assert {"usbl_driver", "estimator", "path_follower"} <= run.nodes_seen
    assert all(code == 0 for code in run.exit_codes.values()), run.exit_codes
    assert run.summary["commands_lost"] == 0
    fixes = [m.message for m in read_messages(run.bag, topics=["/acoustic_fix"], strict=True)]
    # About one fix a second, stamped with its ping (whole seconds from the first truth).
    assert 0.8 * DURATION < len(fixes) <= DURATION + 1
    assert all(m.header.stamp.nanosec == 0 for m in fixes)


def test_the_graph_is_the_headless_run(runs, headless):
    reference, _ = headless
    for run in runs:
        graph = run.trajectory
        index = np.searchsorted(reference.t, graph.t - 1e-9)
        assert graph.t[-1] == pytest.approx(DURATION)
        assert np.max(np.abs(reference.position[index] - graph.position)) < 1e-6
        for name in ("estimate_x", "estimate_y", "estimate_z", "estimate_var_x", "estimate_var_y"):
            assert np.max(np.abs(reference.extra[name][index] - graph.extra[name])) < 1e-9, name
        for name in ("heading_setpoint", "depth_setpoint"):
            known = np.isfinite(graph.extra[name])  # from the controllers' first state on
            assert known.mean() > 0.9
            difference = reference.extra[name][index][known] - graph.extra[name][known]
            assert np.max(np.abs(difference)) < 1e-9, name


def test_the_summary_of_the_recording_is_the_headless_one(runs, headless):
    _, expected = headless
    summary = runs[0].summary
    assert summary["waypoints_reached"] == expected["waypoints_reached"] >= 1
    assert summary["waypoint_times"] == expected["waypoint_times"]
    for got, want in zip(summary["arrival_errors"], expected["arrival_errors"], strict=True):
        assert (got is None and want is None) or got == pytest.approx(want, abs=1e-6)
    # Sampled at the 50 Hz ticks rather than the 100 Hz steps: close, not equal.
    assert summary["cross_track_rms"] == pytest.approx(expected["cross_track_rms"], rel=0.05)
    assert summary["estimate_error_rms"] == pytest.approx(expected["estimate_error_rms"], rel=0.05)


def test_two_runs_record_the_same_data(runs):
    from fish_bringup.bag import read_messages

    data = []
    for run in runs:
        by_topic = defaultdict(list)
        for message in read_messages(run.bag, decode=False, strict=True):
            if message.topic not in WALL_CLOCK_TOPICS | ARRIVAL_ORDER_TOPICS and not (
                message.topic.endswith("/transition_event")
            ):
                by_topic[message.topic].append(message.data)
        data.append(by_topic)
    first, second = data
    assert {"/acoustic_fix", "/odometry/filtered", "/heading_setpoint", "/depth_setpoint"} <= set(
        first
    )
    assert set(first) == set(second)
    for topic in first:
        if topic in SHARED_TOPICS:
            assert sorted(first[topic]) == sorted(second[topic]), topic
        else:
            assert first[topic] == second[topic], f"{topic} differs between the runs"


def test_the_estimator_owns_map_to_odom_to_base_link_and_they_compose_to_its_estimate(runs):
    from fish_bringup.bag import read_messages

    bag = runs[0].bag
    static = [
        (t.header.frame_id, t.child_frame_id)
        for m in read_messages(bag, topics=["/tf_static"], strict=True)
        for t in m.message.transforms
    ]
    assert ("map", "odom") not in static and ("base_link", "imu_link") in static
    estimates = {
        (m.message.header.stamp.sec, m.message.header.stamp.nanosec): m.message.pose.pose.position
        for m in read_messages(bag, topics=["/odometry/filtered"], strict=True)
    }
    parents = defaultdict(set)
    chains = defaultdict(dict)
    for m in read_messages(bag, topics=["/tf"], strict=True):
        for t in m.message.transforms:
            parents[t.child_frame_id].add(t.header.frame_id)
            stamp = (t.header.stamp.sec, t.header.stamp.nanosec)
            chains[stamp][t.child_frame_id] = t.transform.translation
    # One tree: every frame has one parent (REP-105: map -> odom -> base_link -> links).
    assert parents["odom"] == {"map"} and parents["base_link"] == {"odom"}
    assert all(len(p) == 1 for p in parents.values()), parents
    composed = 0
    for stamp, estimate in estimates.items():
        offset, body = chains[stamp]["odom"], chains[stamp]["base_link"]
        for axis in "xyz":
            assert getattr(offset, axis) + getattr(body, axis) == pytest.approx(
                getattr(estimate, axis), abs=1e-9
            )
        composed += 1
    assert composed > 0.9 * DURATION * 8  # every compass reading's estimate
    # The fixes moved map -> odom away from the identity it starts at.
    final = chains[max(estimates)]["odom"]
    assert abs(final.x) + abs(final.y) > 0.01
