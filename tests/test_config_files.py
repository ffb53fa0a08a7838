"""The packages' parameter files and launch arguments say only what the nodes understand.

ROS silently ignores a key of a ``config/*.yaml`` section that its node does not declare
(``simulator.yaml`` once set ``step_rate``, which no node declares), and a section named
after no node. So each ``node_name: {ros__parameters: {...}}`` section is loaded into its
node, built in the test's process on a private context with the file's values as parameter
overrides: every key must be a declared parameter and hold the file's value afterwards, and
the section must name a node of the graph (:data:`fish_bringup.graph.description.NODES`),
the servo driver or a navigation node (started on request).
A second check reads each launch file's ``DeclareLaunchArgument`` calls: each has a
``description``, which ``ros2 launch --show-args`` prints.
"""

import ast
import importlib
import inspect
from pathlib import Path

import pytest
import yaml

from fish_bringup.graph.description import NODES

WORKSPACE = Path(__file__).resolve().parents[1]
CONFIG_FILES = sorted(WORKSPACE.glob("src/*/config/*.yaml"))
LAUNCH_FILES = sorted(WORKSPACE.glob("src/*/launch/*.launch.py"))

# The class of each node of the graph, as "module.Class" (imported when a test needs ROS).
NODE_CLASSES = {
    "simulator": "fish_sim.simulator_node.Simulator",
    "hmr3300_driver": "fish_drivers.hmr3300_node.Hmr3300Driver",
    "pdcr4010_driver": "fish_drivers.pdcr4010_node.Pdcr4010Driver",
    "gait_generator": "fish_control.gait_generator_node.GaitGenerator",
    "heading_controller": "fish_control.heading_controller_node.HeadingController",
    "depth_controller": "fish_control.depth_controller_node.DepthController",
    "recorder": "fish_bringup.nodes.recorder.Recorder",
}
# Nodes started on request: the servo driver (the robot's graph, hardware in the loop) and
# the navigation nodes (the robot's with navigation:=true, a navigation mission's).
ROBOT_NODE_CLASSES = {
    "servo_driver": "fish_drivers.servo_driver_node.ServoDriver",
    "usbl_driver": "fish_drivers.usbl_node.UsblDriver",
    "estimator": "fish_control.estimator_node.Estimator",
    "path_follower": "fish_control.path_follower_node.PathFollower",
}
KNOWN_NODES = set(NODES) | set(ROBOT_NODE_CLASSES)


def parameter_sections(path):
    """Return the ``{node_name: {parameter: value}}`` sections of a ROS parameter file.

    A file none of whose top-level entries has ``ros__parameters`` (e.g. ``vehicle.yaml``)
    is not a parameter file: an empty dict.
    """
    document = yaml.safe_load(path.read_text()) or {}
    sections = {
        name: body
        for name, body in document.items()
        if isinstance(body, dict) and "ros__parameters" in body
    }
    if sections:
        assert sections.keys() == document.keys(), (
            f"{path}: top-level entries without ros__parameters beside node sections: "
            f"{sorted(document.keys() - sections.keys())}"
        )
    return {name: body["ros__parameters"] for name, body in sections.items()}


PARAMETER_SECTIONS = [
    pytest.param(path, name, section, id=f"{path.name}:{name}")
    for path in CONFIG_FILES
    for name, section in parameter_sections(path).items()
]


def safe_overrides(node_name, tmp_path):
    """Return the overrides that keep a node from touching anything outside ``tmp_path``.

    The recorder writes its bag at construction: to ``tmp_path``. A driver with
    ``autostart`` configures itself in its constructor, and configuring opens its transport
    (a serial port with ``transport: serial``): without it the driver stays unconfigured
    and opens nothing.
    """
    if node_name == "recorder":
        return {"output": str(tmp_path / "run.mcap")}
    if node_name.endswith("_driver"):
        return {"autostart": False}
    return {}


def _node_class(node_name):
    module, class_name = {**NODE_CLASSES, **ROBOT_NODE_CLASSES}[node_name].rsplit(".", 1)
    return getattr(importlib.import_module(module), class_name)


def build_node(harness, node_class, overrides, params_file=None):
    """Make ``node_class`` on the harness's private context with ``overrides``.

    Parameters
    ----------
    harness : node_harness.NodeHarness
        Owns the node afterwards (destroys it when closed).
    node_class : type
        An ``rclpy.node.Node`` subclass.
    overrides : dict
        Parameter name -> value.
    params_file : pathlib.Path, optional
        A parameter file read by ROS itself (``--params-file``, as a launch file passes
        it); ``overrides`` take precedence over it.

    Returns
    -------
    rclpy.node.Node
    """
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    parameters = [Parameter(name, value=value) for name, value in overrides.items()]
    cli_args = ["--ros-args", "--params-file", str(params_file)] if params_file else None
    keywords = inspect.signature(node_class).parameters.values()
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in keywords):
        node = node_class(
            context=harness.context, parameter_overrides=parameters, cli_args=cli_args
        )
    else:
        # A node whose constructor passes no keyword arguments to Node (the recorder's):
        # a base placed between it and Node in the method resolution order adds them.
        class OnPrivateContext(Node):
            def __init__(self, node_name, **node_kwargs):
                super().__init__(
                    node_name,
                    context=harness.context,
                    parameter_overrides=parameters,
                    cli_args=cli_args,
                    **node_kwargs,
                )

        node = type(node_class.__name__, (node_class, OnPrivateContext), {})()
    harness.nodes.append(node)
    harness.executor.add_node(node)
    return node


def _plain(value):
    """Return a parameter value comparable with its YAML form (arrays as lists)."""
    if value is None:
        return []  # an empty YAML list, declared dynamically typed, reads back unset
    if isinstance(value, (list, tuple)) or hasattr(value, "tolist"):
        return list(value.tolist() if hasattr(value, "tolist") else value)
    return value


def section_problems(harness, node_name, section, overrides=None, params_file=None):
    """Load one parameter-file section into its node; return what ROS would ignore or lose.

    Parameters
    ----------
    harness : node_harness.NodeHarness
        Private context the node is built on.
    node_name : str
        The section's name.
    section : dict
        The section's ``ros__parameters``: parameter -> value.
    overrides : dict, optional
        Values laid over the section's to keep the node from touching the outside
        (:func:`safe_overrides`); those keys must be declared with the type of the
        section's value.
    params_file : pathlib.Path, optional
        The file the section comes from, then read by ROS's own parser (which matches the
        section to the node by name) instead of passed as overrides.

    Returns
    -------
    list of str
        One line per problem: a section naming no node of the graph, a node of another
        name, an undeclared key, a value the node does not hold. Empty when all is well.
    """
    from rclpy.parameter import Parameter

    if node_name not in KNOWN_NODES:
        return [f"section {node_name!r} names no node of the graph ({sorted(KNOWN_NODES)})"]
    overrides = overrides or {}
    if params_file is None:
        node = build_node(harness, _node_class(node_name), {**section, **overrides})
    else:
        node = build_node(harness, _node_class(node_name), overrides, params_file)
    problems = []
    if node.get_name() != node_name:
        problems.append(f"section {node_name!r} loads into a node named {node.get_name()!r}")
    declared = set(node.list_parameters([], 0).names)
    for key, value in section.items():
        if key not in declared or not node.has_parameter(key):
            problems.append(f"{node_name}: {key!r} is not a declared parameter (ROS ignores it)")
            continue
        parameter = node.get_parameter(key)
        if key in overrides:
            if parameter.type_ != Parameter(key, value=value).type_:
                problems.append(
                    f"{node_name}: {key!r} is {parameter.type_.name}, the file gives {value!r}"
                )
        elif _plain(parameter.value) != value:
            problems.append(
                f"{node_name}: {key!r} holds {parameter.value!r}, the file gives {value!r}"
            )
    return problems


def test_there_are_parameter_files_for_every_node_of_the_graph():
    named = {name for path in CONFIG_FILES for name in parameter_sections(path)}
    assert named >= set(NODES), f"no parameter section for {sorted(set(NODES) - named)}"
    assert set(NODE_CLASSES) == set(NODES)


@pytest.mark.parametrize(("path", "node_name", "section"), PARAMETER_SECTIONS)
def test_every_key_of_a_parameter_file_is_a_declared_parameter_of_its_node(
    harness, tmp_path, path, node_name, section
):
    problems = section_problems(harness, node_name, section, safe_overrides(node_name, tmp_path))
    assert not problems, f"{path.relative_to(WORKSPACE)}:\n" + "\n".join(problems)


@pytest.mark.parametrize(("path", "node_name", "section"), PARAMETER_SECTIONS)
def test_ros_reads_each_parameter_file_into_its_node_as_written(
    harness, tmp_path, path, node_name, section
):
    # ROS's YAML parser, not PyYAML, reads the file, as under ros2 launch.
    problems = section_problems(
        harness, node_name, section, safe_overrides(node_name, tmp_path), params_file=path
    )
    assert not problems, f"{path.relative_to(WORKSPACE)}:\n" + "\n".join(problems)


def test_the_check_finds_an_undeclared_key(harness):
    problems = section_problems(harness, "simulator", {"step_rate": 50})
    assert problems == ["simulator: 'step_rate' is not a declared parameter (ROS ignores it)"]


def test_the_check_through_ros_s_parser_finds_an_undeclared_key(harness, tmp_path):
    path = tmp_path / "simulator.yaml"
    path.write_text(
        yaml.safe_dump({"simulator": {"ros__parameters": {"tick": 0.02, "step_rate": 50}}})
    )
    problems = section_problems(
        harness, "simulator", parameter_sections(path)["simulator"], params_file=path
    )
    assert problems == ["simulator: 'step_rate' is not a declared parameter (ROS ignores it)"]
    assert harness.nodes[-1].get_parameter("tick").value == 0.02


def test_the_check_finds_a_section_of_no_node(harness):
    problems = section_problems(harness, "simulater", {"tick": 0.01})
    assert len(problems) == 1 and "names no node of the graph" in problems[0]


def test_a_value_the_node_refuses_fails_its_construction(harness):
    from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException

    assert section_problems(harness, "simulator", {"tick": 0.01}) == []
    with pytest.raises(InvalidParameterTypeException):
        section_problems(harness, "simulator", {"tick": "fast"})
    with pytest.raises(InvalidParameterValueException):
        section_problems(harness, "simulator", {"tick": -1.0})


def launch_arguments(path):
    """Return the ``DeclareLaunchArgument(...)`` calls of a launch file, as ast nodes."""
    calls = [
        node
        for node in ast.walk(ast.parse(path.read_text(), str(path)))
        if isinstance(node, ast.Call)
    ]
    return [
        call
        for call in calls
        if getattr(call.func, "id", getattr(call.func, "attr", None)) == "DeclareLaunchArgument"
    ]


@pytest.mark.parametrize("path", LAUNCH_FILES, ids=lambda path: path.name)
def test_every_launch_argument_has_a_description(path):
    missing = []
    for call in launch_arguments(path):
        name = ast.unparse(call.args[0]) if call.args else "?"
        description = next((k.value for k in call.keywords if k.arg == "description"), None)
        if description is None or (
            isinstance(description, ast.Constant) and not str(description.value).strip()
        ):
            missing.append(f"line {call.lineno}: {name}")
    assert not missing, f"{path.name}: DeclareLaunchArgument without a description: {missing}"


def test_the_launch_argument_check_sees_a_call_without_description(tmp_path):
    path = tmp_path / "bare.launch.py"
    path.write_text(
        "from launch.actions import DeclareLaunchArgument\n"
        "ARGS = [DeclareLaunchArgument('rate', default_value='1'),\n"
        "        DeclareLaunchArgument('gait', description='named gait')]\n"
    )
    calls = launch_arguments(path)
    assert [any(k.arg == "description" for k in c.keywords) for c in calls] == [False, True]
