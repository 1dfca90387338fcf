"""velkin_core is a pure library: numpy, numba (its compiled kernels) and PyYAML (DH files) only, no ROS
anywhere in it; ruckig only inside velkin_core.jerk_limited's functions, loaded when a jerk-limited plan is made;
Pinocchio, the test and benchmark oracle, is imported by none of the three packages; MuJoCo by none but the
simulator's model module (velkin_nodes/sim_model.py)."""

import ast
import pathlib
import subprocess
import sys

import velkin_core
import velkin_msgs_adapters
import velkin_nodes

PACKAGE = pathlib.Path(velkin_core.__file__).parent
ALLOWED = {"numpy", "numba", "yaml", "math", "dataclasses", "os", "xml", "concurrent", "functools", "itertools", "collections", "typing"}
LAZY = {"ruckig": "jerk_limited.py"}  # optional: imported inside that module's functions only, never at its top level


def imported_roots_of(node):
    if isinstance(node, ast.Import):
        yield from (a.name.split(".")[0] for a in node.names)
    elif isinstance(node, ast.ImportFrom) and node.level == 0:
        yield node.module.split(".")[0]


def imported_roots(path):
    for node in ast.walk(ast.parse(path.read_text())):
        yield from imported_roots_of(node)


def assert_runs(code):
    """code run by a fresh Python exits 0."""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr


def test_every_module_imports_only_numpy_numba_yaml_and_the_standard_library():
    offenders = {
        f"{p.relative_to(PACKAGE)}: {root}"
        for p in PACKAGE.rglob("*.py")
        for root in imported_roots(p)
        if root not in ALLOWED and root not in sys.stdlib_module_names and LAZY.get(root) != p.name
    }
    assert not offenders, offenders


def test_ruckig_is_imported_only_when_a_jerk_limited_plan_is_made():
    top_level = {root for node in ast.parse((PACKAGE / "jerk_limited.py").read_text()).body
                 if isinstance(node, (ast.Import, ast.ImportFrom)) for root in imported_roots_of(node)}
    assert "ruckig" not in top_level
    assert_runs(
        "import sys, velkin_core, velkin_core.trajectory, velkin_core.jerk_limited as jl;"
        "before = 'ruckig' in sys.modules; jl.jerk_limited([0.0], [1.0], jerk_limits=1.0);"
        "print(before, 'ruckig' in sys.modules); sys.exit(0 if (before, 'ruckig' in sys.modules) == (False, True) else 1)"
    )


def loaded_after(imports, roots):
    """The modules under ``roots`` a fresh interpreter has loaded after ``import <imports>`` (the import line)."""
    code = f"import sys, {imports}; print(sorted(m for m in sys.modules if m.split('.')[0] in {tuple(roots)!r}))"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr
    return done.stdout.strip()


def importers(roots):
    """The modules of the three packages (as package/module.py) that import any of ``roots``."""
    packages = [pathlib.Path(m.__file__).parent for m in (velkin_core, velkin_msgs_adapters, velkin_nodes)]
    return {str(p.relative_to(package.parent)) for package in packages for p in package.rglob("*.py")
            if set(roots) & set(imported_roots(p))}


def test_importing_velkin_core_loads_no_ros_and_no_plotting():
    assert loaded_after("velkin_core, velkin_core.urdf, velkin_core.recording",
                        ("rclpy", "rosidl_parser", "sensor_msgs", "matplotlib")) == "[]"


def test_no_package_imports_the_pinocchio_oracle():
    assert not importers({"pinocchio", "pin"})


def test_only_the_simulator_imports_mujoco():
    assert importers({"mujoco"}) == {"velkin_nodes/sim_model.py"}


def test_importing_the_nodes_and_the_command_line_loads_no_mujoco():
    assert loaded_after("velkin_nodes.cli, velkin_nodes.twist_resolver, velkin_nodes.wrench_to_torque, velkin_nodes.demo",
                        ("mujoco",)) == "[]"
