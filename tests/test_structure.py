"""The workspace's structure: one-way layering, no import circle, complete package.xml files.

Imports are read with ``ast`` from every Python file of the packages (imports inside
functions included), so a circle cannot hide behind a deferred import and a dependency that
only one code path needs still has to be declared.
"""

import ast
import re
import sys
import xml.etree.ElementTree as ElementTree
from collections import defaultdict

import pytest

from graph_helpers import WORKSPACE

SRC = WORKSPACE / "src"

# Which of the workspace's packages each package may import: fish_msgs (interfaces) <-
# fish_graph (the graph contract) <- fish_sim, fish_drivers, fish_control <- fish_bringup.
ALLOWED = {
    "fish_msgs": set(),
    "fish_graph": {"fish_msgs"},
    "fish_sim": {"fish_msgs", "fish_graph"},
    "fish_drivers": {"fish_msgs", "fish_graph"},
    "fish_control": {"fish_msgs", "fish_graph"},
    "fish_bringup": {"fish_msgs", "fish_graph", "fish_sim", "fish_drivers", "fish_control"},
}
PYTHON_PACKAGES = [name for name in ALLOWED if name != "fish_msgs"]

# fish_bringup's subpackages, each a job, and which of them each may import: the recordings
# (bag) and scenarios at the bottom, results above them, the headless engine, the sweeps and
# the fit, the graph supervisor, the Foxglove side, the nodes, and the commands (cli) on top.
BRINGUP_LAYERS = {
    "bag": set(),
    "scenario": set(),
    "results": {"bag", "scenario"},
    "headless": {"results", "scenario"},
    "sweep": {"headless", "results", "scenario"},
    "fit": {"bag", "headless", "results", "scenario", "sweep"},
    "optimize": {"headless", "scenario", "sweep"},
    "graph": {"bag", "headless", "results", "scenario"},
    "foxglove": {"bag"},
    "nodes": {"bag", "foxglove", "graph"},
    "cli": {
        "bag",
        "scenario",
        "results",
        "headless",
        "sweep",
        "fit",
        "optimize",
        "graph",
        "foxglove",
    },
}
# At most a handful of modules beside them.
BRINGUP_FLAT = {"__init__"}

# Modules that must stay free of the ROS client library and of the wall clock: the cores,
# and the estimation that stands on the dynamics core.
PURE = re.compile(
    r"^fish_\w+\.core(\.|$)|^fish_graph\.(joints|rotations|bracket_text|safe_yaml"
    r"|share|hydrostatics|keys|joint_programs)$"
    r"|^fish_sim\.identification(\.|$)"
    r"|^fish_bringup\.foxglove\.scene$|^fish_bringup\.optimize\.(program|steady_state)$"
)
# Within a package, layers that must not reach the one above them (directly or through any
# other module): the dynamics core knows nothing of the identification that uses it.
INNER_LAYERS = {"fish_sim.core": {"fish_sim.identification"}}
ROS_CLIENT = {"rclpy", "rosidl_runtime_py", "launch", "launch_ros"}
WALL_CLOCK = {"time", "datetime"}

# Import names that are not ROS packages, with their rosdep keys.
ROSDEP_KEYS = {
    "numpy": "python3-numpy",
    "scipy": "python3-scipy",
    "yaml": "python3-yaml",
    "serial": "python3-serial",
    "matplotlib": "python3-matplotlib",
    "tqdm": "python3-tqdm",
    "pydantic": "python3-pydantic",
    "pytest": "python3-pytest",
    "hypothesis": "python3-hypothesis",
    "psutil": "python3-psutil",
    "PIL": "python3-pil",
}
# Import names with no rosdep key, by their PyPI distribution: package.xml names them in a
# comment ``<!-- PyPI only (no rosdep key): NAME -->``.
PYPI_ONLY = {
    "jax": "jax",
    "mcap": "mcap",
    "mcap_ros2": "mcap-ros2-support",
    "rosbags": "rosbags",
    "websockets": "websockets",
    "distributed": "distributed",
    "dask": "dask",
}
# ROS packages the workspace imports (the import name is the package name).
ROS_PACKAGES = {
    "rclpy",
    "rcl_interfaces",
    "lifecycle_msgs",
    "builtin_interfaces",
    "std_msgs",
    "std_srvs",
    "sensor_msgs",
    "nav_msgs",
    "geometry_msgs",
    "diagnostic_msgs",
    "rosgraph_msgs",
    "tf2_msgs",
    "visualization_msgs",
    "ament_index_python",
    "launch",
    "launch_ros",
    "rosidl_runtime_py",
    "rosbag2_py",
} | set(ALLOWED)


def _python_files(package):
    root = SRC / package
    return [p for p in sorted(root.rglob("*.py")) if p.name != "setup.py"]


def _module_name(package, path):
    parts = list(path.relative_to(SRC / package).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(path, module):
    """Yield every absolute module name a file imports (relative imports resolved)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    is_package = path.name == "__init__.py"
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".")
                if not is_package:
                    base = base[:-1]
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module
            yield target
            for alias in node.names:
                yield f"{target}.{alias.name}"


def _project_graph():
    """Return ``{module: set of project modules it imports}`` and ``{module: path}``."""
    paths = {}
    for package in PYTHON_PACKAGES:
        for path in _python_files(package):
            if "test" in path.relative_to(SRC / package).parts[:1]:
                continue
            paths[_module_name(package, path)] = path
    graph = {}
    for module, path in paths.items():
        graph[module] = {
            name for name in _imports(path, module) if name in paths and name != module
        }
    return graph, paths


def _cycles(graph):
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(node):
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for succ in graph[node]:
            if succ not in index:
                visit(succ)
                low[node] = min(low[node], low[succ])
            elif succ in on_stack:
                low[node] = min(low[node], index[succ])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return found


def test_no_import_circle_counting_imports_inside_functions():
    graph, _ = _project_graph()
    assert len(graph) > 50, "the walk found too few modules to mean anything"
    assert _cycles(graph) == []


def test_the_cycle_finder_sees_a_circle():
    # The check above is only worth something if a circle is found when there is one.
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert _cycles(graph) == [["a", "b", "c"]]


@pytest.mark.parametrize("package", PYTHON_PACKAGES)
def test_imports_only_go_down_the_layers(package):
    upward = []
    for path in _python_files(package):
        module = _module_name(package, path)
        for name in _imports(path, module):
            top = name.split(".")[0]
            if top in ALLOWED and top != package and top not in ALLOWED[package]:
                upward.append(f"{path.relative_to(WORKSPACE)} imports {name}")
    assert upward == []


def test_fish_bringups_subpackages_import_one_way():
    graph, _ = _project_graph()
    found = {m.split(".")[1] for m in graph if m.startswith("fish_bringup.")}
    flat = {
        m.split(".", 1)[1]
        for m in graph
        if m.count(".") == 1
        and m.startswith("fish_bringup.")
        and not any(other.startswith(m + ".") for other in graph)
    }
    assert flat <= BRINGUP_FLAT, f"modules left flat in fish_bringup: {sorted(flat)}"
    assert found - BRINGUP_FLAT == set(BRINGUP_LAYERS), sorted(found)
    upward = [
        f"{module} imports {name}"
        for module, names in graph.items()
        if module.startswith("fish_bringup.") and module.count(".") >= 1
        for name in names
        if name.startswith("fish_bringup.")
        and (own := module.split(".")[1]) in BRINGUP_LAYERS
        and (other := name.split(".")[1]) != own
        and other not in BRINGUP_LAYERS[own]
    ]
    assert upward == []


def test_fish_msgs_holds_interfaces_only():
    assert list((SRC / "fish_msgs").rglob("*.py")) == []


def _reachable(graph, module):
    """Return ``module`` and every project module it imports, directly or through others."""
    seen, todo = set(), [module]
    while todo:
        current = todo.pop()
        if current not in seen:
            seen.add(current)
            todo.extend(graph[current])
    return sorted(seen)


def test_pure_cores_never_reach_rclpy_or_the_wall_clock():
    graph, paths = _project_graph()
    pure = sorted(m for m in graph if PURE.search(m))
    assert len(pure) > 10
    problems = []
    for module in pure:
        for current in _reachable(graph, module):
            external = {n.split(".")[0] for n in _imports(paths[current], current)}
            reached = external & ROS_CLIENT
            if current == module:
                reached |= external & WALL_CLOCK
            if reached:
                problems.append(f"{module} reaches {sorted(reached)} through {current}")
    assert problems == []


def _within(module, prefix):
    return module == prefix or module.startswith(prefix + ".")


def test_inner_layers_never_reach_the_layers_above_them():
    graph, _ = _project_graph()
    problems = []
    for inner, above in INNER_LAYERS.items():
        members = sorted(m for m in graph if _within(m, inner))
        assert members, f"no module of {inner}: update INNER_LAYERS"
        for prefix in above:
            assert any(_within(m, prefix) for m in graph), f"no module of {prefix}"
        problems += [
            f"{module} reaches {current}"
            for module in members
            for current in _reachable(graph, module)
            if any(_within(current, prefix) for prefix in above)
        ]
    assert problems == []


def _declared(package):
    """Return the package.xml dependency names and the PyPI-only names of its comments."""
    text = (SRC / package / "package.xml").read_text()
    root = ElementTree.fromstring(text)
    tags = ("depend", "exec_depend", "build_depend", "buildtool_depend", "test_depend")
    runtime = {e.text.strip() for tag in tags[:4] for e in root.iter(tag)}
    test = {e.text.strip() for e in root.iter("test_depend")}
    pypi = set()
    for line in re.findall(r"<!--\s*PyPI only \(no rosdep key\):(.*?)-->", text):
        pypi |= {name.strip() for name in line.split(",") if name.strip()}
    return runtime, test, pypi


def _local_modules(package):
    """Top-level names importable from the package's own test folders (test helpers)."""
    names = {p.stem for p in (SRC / package / "test").glob("*.py")}
    return names | {p.stem for p in (WORKSPACE / "tests").glob("*.py")}


def _requirement(name):
    if name in ROS_PACKAGES:
        return name, False
    if name in ROSDEP_KEYS:
        return ROSDEP_KEYS[name], False
    if name in PYPI_ONLY:
        return PYPI_ONLY[name], True
    return None, False


@pytest.mark.parametrize("package", PYTHON_PACKAGES)
def test_package_xml_declares_every_import(package):
    runtime, test, pypi = _declared(package)
    local = _local_modules(package)
    missing, unknown = [], set()
    for path in _python_files(package):
        in_test = path.relative_to(SRC / package).parts[0] == "test"
        module = _module_name(package, path)
        for name in _imports(path, module):
            top = name.split(".")[0]
            if not top or top == package or top in sys.stdlib_module_names or top in local:
                continue
            key, pypi_only = _requirement(top)
            if key is None:
                unknown.add(top)
            elif pypi_only:
                if key not in pypi:
                    missing.append(f"{key} (PyPI-only comment), imported by {module}")
            elif key not in runtime and not (in_test and key in test):
                kind = "test_depend" if in_test else "exec_depend"
                missing.append(f"{kind} {key}, imported by {module}")
    assert not unknown, f"classify these imports in {__name__}: {sorted(unknown)}"
    assert sorted(set(missing)) == []


def test_every_import_name_is_classified_once():
    tables = [ROSDEP_KEYS, PYPI_ONLY, ROS_PACKAGES]
    counts = defaultdict(int)
    for table in tables:
        for name in table:
            counts[name] += 1
    assert [name for name, count in counts.items() if count > 1] == []


def test_launch_files_are_counted_with_their_package():
    launch_files = list(SRC.glob("*/launch/*.launch.py"))
    assert launch_files
    for path in launch_files:
        package = path.relative_to(SRC).parts[0]
        assert path in _python_files(package)


# ruff's PLR0915 (pylint's too-many-statements, max-statements 40 in ruff.toml) asks a
# longer function to say why it is one piece; none is over this many statements at all.
MOST_STATEMENTS = 50


def _statements(function):
    """Count a function's statements, simple and compound, each once (nested functions' not)."""
    count, todo = 0, list(function.body)
    while todo:
        node = todo.pop()
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            continue
        count += 1
        for field in ("body", "orelse", "finalbody", "handlers", "cases"):
            todo.extend(n for n in getattr(node, field, []) if isinstance(n, ast.AST))
    return count


def _says_why_it_is_one_piece(lines, function):
    """Whether a ``# One piece:`` comment stands in the comment lines right above the def.

    Decorators may stand between; ``lines`` are the file's.
    """
    first = function.decorator_list[0].lineno if function.decorator_list else function.lineno
    above = []
    for line in reversed(lines[: first - 1]):
        if not line.strip().startswith("#"):
            break
        above.append(line.strip())
    return any(line.startswith("# One piece:") for line in above)


def _functions(skipped_folders):
    """Yield ``(where, lines, function)`` of every function in src/ outside those folders.

    ``where`` is ``path:line name``, ``lines`` the file's lines.
    """
    paths = [
        p for p in sorted(SRC.rglob("*.py")) if not skipped_folders & set(p.relative_to(SRC).parts)
    ]
    assert len(paths) > 100
    for path in paths:
        text = path.read_text()
        lines = text.splitlines()
        for node in ast.walk(ast.parse(text, filename=str(path))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                yield f"{path.relative_to(WORKSPACE)}:{node.lineno} {node.name}", lines, node


def test_functions_are_short_or_say_why_they_are_one_piece():
    too_long, unexplained = [], []
    for where, lines, node in _functions({"test"}):
        if _statements(node) > MOST_STATEMENTS:
            too_long.append(f"{where} ({_statements(node)} statements)")
        if "noqa: PLR0915" in lines[node.lineno - 1] and not _says_why_it_is_one_piece(
            lines, node
        ):
            unexplained.append(where)
    assert too_long == [], f"split these: {too_long}"
    assert unexplained == [], f"say why each is one piece (# One piece: ...): {unexplained}"


def test_the_statement_count_counts_each_statement_once():
    # Six statements: an assignment, a for with one in its body, an if/else with one each.
    tree = ast.parse(
        "def f(x):\n    y = 1\n    for i in x:\n        y += i\n"
        "    if y:\n        return y\n    else:\n        return 0\n"
    )
    assert _statements(tree.body[0]) == 6


# Issue 30's "short functions", in formatted lines: a function's body (after its docstring)
# is at most MOST_BODY_LINES long; one over ONE_PIECE_LINES says why it is one piece, as a
# PLR0915 one does, and at most MOST_ONE_PIECE are.
MOST_BODY_LINES = 90
ONE_PIECE_LINES = 60
MOST_ONE_PIECE = 8


def _body_lines(function):
    """Count a function's lines from its first statement after the docstring to its end."""
    first = function.body[0]
    docstring = (
        isinstance(first, ast.Expr)
        and isinstance(first.value, ast.Constant)
        and isinstance(first.value.value, str)
    )
    start = first.end_lineno + 1 if docstring else first.lineno
    return function.end_lineno - start + 1


def test_function_bodies_are_short_and_the_long_ones_few_and_explained():
    too_long, unexplained, long_ones = [], [], []
    for where, lines, node in _functions({"test", "launch"}):
        length = _body_lines(node)
        if length <= ONE_PIECE_LINES:
            continue
        where = f"{where} ({length} lines)"
        long_ones.append(where)
        if length > MOST_BODY_LINES:
            too_long.append(where)
        elif not _says_why_it_is_one_piece(lines, node):
            unexplained.append(where)
    assert too_long == [], f"split these: {too_long}"
    assert unexplained == [], f"split these or say why each is one piece: {unexplained}"
    assert len(long_ones) <= MOST_ONE_PIECE, (
        f"at most {MOST_ONE_PIECE} over {ONE_PIECE_LINES}: {long_ones}"
    )


def test_the_body_count_starts_after_the_docstring():
    # A docstring of three lines, then a body of two; without the docstring three.
    tree = ast.parse(
        'def f(x):\n    """Do.\n\n    More."""\n    y = x\n    return y\n'
        "def g(x):\n    y = x\n    z = y\n    return z\n"
    )
    assert [_body_lines(function) for function in tree.body] == [2, 3]
