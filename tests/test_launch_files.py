"""The shipped launch files: well-formed, and naming only installed nodes and files.

``launch`` and ``launch_ros`` come with a ROS 2 distribution, not from PyPI: where they are
importable each launch description is also built; elsewhere that part is skipped.
"""

import ast
import importlib.util

import pytest
from test_workspace import node_scripts

from graph_helpers import WORKSPACE

LAUNCH_FILES = sorted(WORKSPACE.glob("src/*/launch/*.launch.py"))
# Nodes of a ROS 2 distribution that a launch file may start (package -> executable).
DISTRIBUTION_NODES = {"robot_state_publisher": "robot_state_publisher"}


def _node_calls(tree):
    for call in ast.walk(tree):
        if isinstance(call, ast.Call) and getattr(call.func, "id", "") == "Node":
            yield {k.arg: k.value for k in call.keywords}


def test_every_package_ships_a_launch_file():
    packages = {path.parts[-3] for path in LAUNCH_FILES}
    assert packages == {"fish_sim", "fish_drivers", "fish_control", "fish_bringup"}


@pytest.mark.parametrize("path", LAUNCH_FILES, ids=lambda p: p.name)
def test_launch_file_names_installed_executables_and_configs(path):
    tree = ast.parse(path.read_text())
    assert any(
        isinstance(f, ast.FunctionDef) and f.name == "generate_launch_description"
        for f in tree.body
    )
    calls = list(_node_calls(tree))
    assert calls, "no launch_ros Node in the file"
    for keywords in calls:
        package = keywords.get("package")
        executable = keywords.get("executable")
        if (
            isinstance(package, ast.Constant)
            and isinstance(executable, ast.Constant)
            and package.value in DISTRIBUTION_NODES
        ):
            # A node of the distribution, started only where it is installed.
            assert DISTRIBUTION_NODES[package.value] == executable.value
            continue
        if isinstance(package, ast.Constant) and isinstance(executable, ast.Constant):
            assert executable.value in node_scripts(package.value)
        # Each node stops with the launch process, even one killed or one that exits
        # without stopping it (fish_graph.node_main.supervised_by_this_process).
        env = keywords.get("additional_env")
        assert isinstance(env, ast.Call) and env.func.id == "supervised_by_this_process"
    text = path.read_text()
    for name in (
        "simulator.yaml",
        "drivers.yaml",
        "control.yaml",
        "recorder.yaml",
        "servo_driver.yaml",
    ):
        if name in text:
            assert list(WORKSPACE.glob(f"src/*/config/{name}")), name


@pytest.mark.parametrize("path", LAUNCH_FILES, ids=lambda p: p.name)
def test_launch_description_builds_where_launch_is_installed(ros, path):
    if importlib.util.find_spec("launch_ros") is None:
        pytest.skip("launch_ros is not installed (it is not on PyPI)")
    spec = importlib.util.spec_from_file_location(path.stem.replace(".", "_"), path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.generate_launch_description().entities


def test_the_graph_description_names_installed_executables_and_config_files():
    from fish_bringup.graph.description import CONFIG_FILES, NAVIGATION_NODES, NODES, ROBOT_NODES

    every = {**NODES, **ROBOT_NODES, **NAVIGATION_NODES}
    assert set(CONFIG_FILES) == set(every)
    for name, (package, executable) in every.items():
        assert executable in node_scripts(package), (name, package, executable)
        config_package, file_name = CONFIG_FILES[name]
        config = WORKSPACE / "src" / config_package / "config" / file_name
        assert config.is_file(), config
        assert name in config.read_text(), f"{config} has no section for {name}"


def test_sim_time_puts_the_whole_loop_in_lockstep():
    from fish_bringup.graph.description import NODES, sim_time_parameters

    params = sim_time_parameters(list(NODES), 50.0)
    # Paused until fish_bringup.nodes.lockstep_release (or fish run --ros) sees the loop up.
    assert params["simulator"] == {
        "publish_clock": True,
        "lockstep": True,
        "tick": 0.02,
        "start_paused": True,
    }
    assert all(params[name]["use_sim_time"] for name in NODES if name != "simulator")
    assert params["depth_controller"]["lockstep_source"] == "pdcr4010_driver"
    assert params["heading_controller"]["lockstep_source"] == "hmr3300_driver"
    assert params["gait_generator"]["lockstep_controllers"] == [
        "depth_controller",
        "heading_controller",
    ]
    assert params["hmr3300_driver"]["lockstep"] and params["pdcr4010_driver"]["lockstep"]
    # Without a controller the gait generator waits for none; without lockstep nobody waits.
    assert (
        sim_time_parameters(["simulator", "gait_generator"], 50.0)["gait_generator"][
            "lockstep_controllers"
        ]
        == []
    )
    free = sim_time_parameters(list(NODES), 50.0, lockstep=False)
    assert free["simulator"] == {"publish_clock": True, "lockstep": False}
    assert not any("lockstep" in values for name, values in free.items() if name != "simulator")


def test_each_loop_node_waits_for_the_progress_of_the_nodes_of_the_run_it_depends_on():
    from fish_bringup.graph.description import NAVIGATION_NODES, loop_inputs

    run = ["recorder", "simulator", "pdcr4010_driver", "gait_generator", "depth_controller"]
    inputs = loop_inputs(run)
    # The recorder is not in the loop, but the release waits for it to hear the mission.
    assert set(inputs) == {
        "recorder",
        "simulator",
        "pdcr4010_driver",
        "gait_generator",
        "depth_controller",
    }
    assert inputs["recorder"][:3] == ("/sim/odom", "/servo_command", "/gait_state")
    progress = {
        name: [t for t in topics if t.endswith("/lockstep_progress")]
        for name, topics in inputs.items()
    }
    # The gait generator waits for the controller that runs, not for an absent one; the
    # recorder for every node that reports, so that it records their progress from tick 0.
    assert progress == {
        "recorder": ["/pdcr4010_driver/lockstep_progress", "/depth_controller/lockstep_progress"],
        "simulator": [],
        "pdcr4010_driver": [],
        "gait_generator": ["/depth_controller/lockstep_progress"],
        "depth_controller": ["/pdcr4010_driver/lockstep_progress"],
    }
    # With navigation the controllers also wait for the path follower, it for the
    # estimator, the estimator for the three drivers.
    navigation = loop_inputs([*run, "heading_controller", "hmr3300_driver", *NAVIGATION_NODES])
    assert "/path_follower/lockstep_progress" in navigation["depth_controller"]
    assert "/depth_setpoint" in navigation["depth_controller"]
    assert "/estimator/lockstep_progress" in navigation["path_follower"]
    assert {
        "/hmr3300_driver/lockstep_progress",
        "/pdcr4010_driver/lockstep_progress",
        "/usbl_driver/lockstep_progress",
    } <= set(navigation["estimator"])
    assert "/clock" in inputs["gait_generator"] and "/depth" in inputs["depth_controller"]


@pytest.mark.slow
def test_the_launch_graph_in_lockstep_is_released_once_the_loop_is_up(
    ros, env, domain_id, tmp_path
):
    """The nodes of ``sim.launch.py use_sim_time:=true`` start paused and are released.

    Started at once with their config files and the sim-time rule (as launch starts them),
    plus ``lockstep_release``: the simulator waits paused, the release node lets it go and
    exits 0, and simulated time advances.
    """
    import yaml

    from fish_bringup.graph.description import (
        CONFIG_FILES,
        LOOP_INPUTS,
        NODES,
        RELEASE,
        sim_time_parameters,
    )
    from graph_helpers import executable, graph_probe, process_group

    overrides = sim_time_parameters(list(NODES), 50.0)
    overrides["recorder"]["output"] = str(tmp_path / "run.mcap")
    overrides[RELEASE[1]] = {"nodes": [n for n in NODES if n in LOOP_INPUTS]}
    with process_group(env, tmp_path) as group, graph_probe(domain_id) as probe:
        for name, (package, script) in [*NODES.items(), (RELEASE[1], RELEASE)]:
            files = []
            if name in CONFIG_FILES:
                config_package, file_name = CONFIG_FILES[name]
                files.append(
                    WORKSPACE
                    / "install"
                    / config_package
                    / "share"
                    / config_package
                    / "config"
                    / file_name
                )
            extra = tmp_path / f"{name}.params.yaml"
            extra.write_text(yaml.safe_dump({name: {"ros__parameters": overrides[name]}}))
            arguments = [a for f in [*files, extra] for a in ("--params-file", str(f))]
            group.start(name, [executable(package, script), "--ros-args", *arguments])
        release = group.processes[RELEASE[1]]
        assert release.wait(timeout=120.0) == 0, group.log_tail(RELEASE[1])
        assert "simulator is released" in group.log(RELEASE[1])
        from rosgraph_msgs.msg import Clock

        ticks = []
        probe.node.create_subscription(Clock, "/clock", ticks.append, 10)
        assert probe.spin_until(lambda: len(ticks) >= 5, timeout=60.0), group.log_tail("simulator")
        assert ticks[-1].clock.sec * 10**9 + ticks[-1].clock.nanosec > 0
