"""The shipped launch files: well-formed, and naming only installed nodes and files.

``launch`` and ``launch_ros`` come with a ROS 2 distribution, not from PyPI: where they are
importable each launch description is also built; elsewhere that part is skipped.
"""

import ast
import importlib.util

import pytest
from test_workspace import console_scripts

from graph_helpers import WORKSPACE

LAUNCH_FILES = sorted(WORKSPACE.glob("src/*/launch/*.launch.py"))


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
    assert any(isinstance(f, ast.FunctionDef) and f.name == "generate_launch_description"
               for f in tree.body)
    calls = list(_node_calls(tree))
    assert calls, "no launch_ros Node in the file"
    for keywords in calls:
        package = keywords.get("package")
        executable = keywords.get("executable")
        if isinstance(package, ast.Constant) and isinstance(executable, ast.Constant):
            assert executable.value in console_scripts(package.value)
    text = path.read_text()
    for name in ("simulator.yaml", "drivers.yaml", "control.yaml", "recorder.yaml"):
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
