"""``fish run --ros``: every scenario form maps onto the gait generator's parameters.

:func:`fish_bringup.graph.parameters.node_parameters` is checked in-process (no graph): for every
shipped scenario the gait generator's parameters, read back as the node reads them, give
the headless run's command; the parameters are accepted by the node itself; what only the
graph refuses is still refused, by ``--check`` too.
"""

import math
from pathlib import Path

import numpy as np
import pytest

from fish_bringup import cli
from fish_bringup.graph.parameters import gait_parameters, node_parameters
from fish_bringup.scenario import ScenarioError, load_scenario
from fish_bringup.scenario import model as scenario_model
from fish_control.core import joint_program
from fish_control.core.gait_library import make_gait
from fish_control.core.joint_program import program_from_parameters
from fish_control.core.validation import gait_keywords

SCENARIOS = sorted((Path(__file__).resolve().parents[1] / "scenarios").glob("*.yaml"))
# The gait generator's defaults for what a scenario's gait section leaves out.
NODE_DEFAULTS = {
    "amplitudes": [math.radians(24.0), math.radians(36.0)],
    "frequency": 14.0,
    "bias": 0.0,
}


def _node_command(values, t):
    """Return the gait generator's command at t s from its origin, by its parameters.

    The gait and the program, without controller contributions.
    """
    settings = {**NODE_DEFAULTS, **values}
    gait = make_gait(
        settings["gait"],
        **gait_keywords(
            settings["gait"], settings["amplitudes"], settings["frequency"], settings["bias"]
        ),
    )
    return gait.angles(t) + program_from_parameters(values).angles(t)


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_every_scenario_runs_through_the_graph_with_its_own_command(path, tmp_path):
    scenario = load_scenario(path)
    params = node_parameters(scenario, tmp_path / "run.mcap", 0.0)
    values = params["gait_generator"]
    times = np.linspace(0.0, 3.0, 151)
    if scenario.gait is None:
        # open loop: the program on a neutral gait is the headless command
        assert values["gait"] == "neutral"
        expected = [scenario.joint_command(t) for t in times]
    else:
        # a gait and its controllers: the gait's own parameters, as before
        expected = [
            make_gait(
                scenario.gait.name,
                **gait_keywords(
                    scenario.gait.name, scenario.gait.amplitudes, scenario.gait.frequency, 0.0
                ),
            ).angles(t)
            + scenario.joint_command(t)
            for t in times
        ]
    got = [_node_command(values, t) for t in times]
    assert np.max(np.abs(np.array(got) - np.array(expected))) < 1e-14
    # the servos start at the first command, as the headless run starts them
    assert params["simulator"]["initial_joints"] == pytest.approx(list(expected[0]), abs=1e-15)
    if scenario.thrust is not None:
        assert params["simulator"]["thrust"] == [
            scenario.thrust.magnitude,
            *scenario.thrust.direction,
        ]


def test_a_gait_scenario_maps_to_exactly_the_gait_parameters_of_before():
    scenario = load_scenario(next(p for p in SCENARIOS if p.stem == "depth_hold"))
    assert gait_parameters(scenario) == {
        "gait": "forward",
        "rate": 50.0,
        "frequency": 14.0,
        "amplitudes": [0.4188790204786391, 0.6283185307179586],
    }


def test_a_gait_with_a_fin_program_beside_a_heading_loop_keeps_both(tmp_path):
    scenario = load_scenario(
        next(p for p in SCENARIOS if p.stem == "heading_track"),
        overrides=["joints.pectoral_right={bias: 0.1, terms: [[0.05, 3.0, 0.5]]}"],
    )
    values = node_parameters(scenario, tmp_path / "run.mcap", 0.0)["gait_generator"]
    assert values["gait"] == "forward" and values["joint_bias"] == [0.0, 0.0, 0.1, 0.0]
    assert values["joint_terms_pectoral_right"] == [0.05, 3.0, 0.5]
    assert "heading_controller" in values["lockstep_controllers"]


def test_the_node_accepts_the_parameters_of_every_scenario(harness, tmp_path):
    from fish_control.gait_generator_node import GaitGenerator

    for path in SCENARIOS:
        values = gait_parameters(load_scenario(path))
        node = harness.add_node(GaitGenerator, **values)
        for name, value in values.items():
            held = node.get_parameter(name).value
            assert (list(held) if isinstance(value, list) else held) == value, (path, name)


def test_the_program_ranges_are_the_scenario_schemas():
    # A scenario that validates is a program the node accepts, and nothing more.
    assert joint_program.MAX_JOINT_ANGLE == scenario_model.MAX_JOINT_ANGLE
    assert joint_program.MAX_TERMS == scenario_model.MAX_TERMS
    assert joint_program.FREQUENCY_RANGE.high == scenario_model.MAX_FREQUENCY
    for override, accepted in (
        ("[[0.1, 200.0, 100.0]]", True),
        ("[[0.1, 200.1, 0.0]]", False),
        ("[[0.1, 1.0, -100.1]]", False),
    ):
        text = f"joints.caudal={{terms: {override}}}"
        path = next(p for p in SCENARIOS if p.stem == "dolphin_experiment")
        if accepted:
            values = gait_parameters(load_scenario(path, overrides=[text]))
            program_from_parameters(values)
        else:
            with pytest.raises(ScenarioError):
                load_scenario(path, overrides=[text])


def test_what_only_the_graph_refuses_is_refused_by_check_too(tmp_path, capsys):
    path = next(p for p in SCENARIOS if p.stem == "dolphin_experiment")
    scenario = load_scenario(path, overrides=["sensors.model=ideal"])
    with pytest.raises(ScenarioError, match="sensors.model"):
        node_parameters(scenario, tmp_path / "run.mcap", 0.0)
    status = cli.main(
        [
            "run",
            str(path),
            "--ros",
            "--check",
            "--set",
            "sensors.model=ideal",
            "--run-dir",
            str(tmp_path / "run"),
        ]
    )
    assert status == 2 and "`ideal` sensors exist only in-process" in capsys.readouterr().err
    status = cli.main(["run", str(path), "--ros", "--check", "--run-dir", str(tmp_path / "r")])
    assert status == 0 and "ok" in capsys.readouterr().out


def test_the_servo_drivers_file_holds_the_vehicle_files_servo_limits():
    # hardware.launch.py passes them from the vehicle file; the package's file must agree, as
    # a servo driver started alone takes its file's.
    import yaml

    from fish_bringup.graph.description import servo_limits
    from fish_sim.core import load_vehicle

    path = Path(__file__).resolve().parents[3] / "src/fish_drivers/config/servo_driver.yaml"
    file = yaml.safe_load(path.read_text())["servo_driver"]["ros__parameters"]
    limits = servo_limits(load_vehicle())
    assert limits == {"travel_deg": [60.0] * 4, "rate_limit_deg_s": [600.0, 600.0, 545.0, 545.0]}
    assert {key: file[key] for key in limits} == limits


def test_hardware_in_the_loop_puts_the_servo_driver_between_gait_generator_and_simulator(
    tmp_path, capsys
):
    from fish_bringup.graph.description import HIL_NODE, loop_inputs, remaps, servo_limits

    path = next(p for p in SCENARIOS if p.stem == "depth_hold")
    scenario = load_scenario(path)
    params = node_parameters(scenario, tmp_path / "run", 0.0, servo_driver=True)
    driver = params[HIL_NODE]
    assert driver == {
        **servo_limits(scenario.load_vehicle()),
        "use_sim_time": True,
        "lockstep": True,
        "transport": "sim",
    }
    nodes = list(params)
    # The simulator reads the driver's read-back, the driver the gait generator's command,
    # and the driver's joint_states leave the simulator's truth alone.
    assert remaps("simulator", nodes) == {"servo_command": "servo_driver/reported"}
    assert remaps(HIL_NODE, nodes) == {"joint_states": "servo_driver/joint_states"}
    assert remaps("gait_generator", nodes) == {}
    inputs = loop_inputs(nodes)
    assert inputs["simulator"] == ("/servo_driver/reported",)
    assert inputs[HIL_NODE] == ("/servo_command",)
    # Without the driver nothing is remapped.
    assert remaps("simulator", [n for n in nodes if n != HIL_NODE]) == {}
    # Lockstep only: the driver keeps the commands' time.
    with pytest.raises(ScenarioError, match="lockstep"):
        node_parameters(scenario, tmp_path / "run", 1.0, lockstep=False, servo_driver=True)
    status = cli.main(
        [
            "run",
            str(path),
            "--ros",
            "--check",
            "--no-lockstep",
            "--servo-driver",
            "--run-dir",
            str(tmp_path / "r"),
        ]
    )
    assert status == 2 and "lockstep" in capsys.readouterr().err
    assert cli.main(["run", str(path), "--servo-driver"]) == 2
    assert "only a run with --ros has a servo driver" in capsys.readouterr().err


def test_the_robots_graph_puts_every_driver_on_its_port_and_navigation_on_request():
    from fish_bringup.graph.description import (
        CONFIG_FILES,
        NAVIGATION_NODES,
        ROBOT_NODES,
        ROBOT_PORTS,
        robot_parameters,
        servo_limits,
    )
    from fish_sim.core import load_vehicle

    vehicle = load_vehicle()
    ports = {argument: f"/dev/fish_{argument}" for argument in ROBOT_PORTS.values()}
    plain = robot_parameters(vehicle, "/data/robot", ports, dry_run=False, navigation=False)
    assert list(plain) == list(ROBOT_NODES)
    assert plain["recorder"] == {"output": "/data/robot"}
    for name in ("hmr3300_driver", "pdcr4010_driver"):
        assert plain[name] == {"transport": "serial", "port": f"/dev/fish_{ROBOT_PORTS[name]}"}
    assert plain["servo_driver"] == {
        "transport": "serial",
        "port": "/dev/fish_servo_port",
        **servo_limits(vehicle),
    }
    dry = robot_parameters(vehicle, "/data/robot", ports, dry_run=True, navigation=True)
    assert dry["servo_driver"]["transport"] == "sim"
    assert dry["hmr3300_driver"]["transport"] == "serial"  # the sensors stay real
    # Navigation: the USBL driver on its line, and the estimator owns map -> odom -> base_link
    # (nothing else publishes map -> odom on the robot).
    assert list(dry) == [*ROBOT_NODES, *NAVIGATION_NODES]
    assert dry["usbl_driver"] == {"transport": "serial", "port": "/dev/fish_usbl_port"}
    assert dry["estimator"] == {"publish_tf": True}
    assert dry["path_follower"] == {}
    assert set(dry) <= set(CONFIG_FILES)


def test_the_hardware_launch_file_declares_every_port_and_navigation():
    import ast

    from fish_bringup.graph.description import ROBOT_PORTS

    path = Path(__file__).resolve().parents[1] / "launch/hardware.launch.py"
    declared = {
        call.args[0].value
        for call in ast.walk(ast.parse(path.read_text()))
        if isinstance(call, ast.Call) and getattr(call.func, "id", "") == "DeclareLaunchArgument"
    }
    assert set(ROBOT_PORTS.values()) | {"navigation", "dry_run"} <= declared
