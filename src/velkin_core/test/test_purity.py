"""velkin_core is a pure library: numpy, numba (its compiled kernels) and PyYAML (DH files) only, no ROS
anywhere in it; Pinocchio, the test and benchmark oracle, is imported by none of the three packages."""

import ast
import pathlib
import subprocess
import sys

import velkin_core
import velkin_msgs_adapters
import velkin_nodes

PACKAGE = pathlib.Path(velkin_core.__file__).parent
ALLOWED = {"numpy", "numba", "yaml", "math", "dataclasses", "os", "xml", "concurrent", "functools", "itertools", "collections", "typing"}


def imported_roots(path):
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0:
            yield node.module.split(".")[0]


def test_every_module_imports_only_numpy_numba_yaml_and_the_standard_library():
    offenders = {
        f"{p.relative_to(PACKAGE)}: {root}"
        for p in PACKAGE.rglob("*.py")
        for root in imported_roots(p)
        if root not in ALLOWED and root not in sys.stdlib_module_names
    }
    assert not offenders, offenders


def test_importing_velkin_core_loads_no_ros_and_no_plotting():
    code = (
        "import sys, velkin_core, velkin_core.urdf, velkin_core.recording;"
        "bad = [m for m in sys.modules if m.split('.')[0] in ('rclpy', 'rosidl_parser', 'sensor_msgs', 'matplotlib')];"
        "print(bad); sys.exit(1 if bad else 0)"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr


def test_no_package_imports_the_pinocchio_oracle():
    packages = [pathlib.Path(m.__file__).parent for m in (velkin_core, velkin_msgs_adapters, velkin_nodes)]
    offenders = {
        str(p) for package in packages for p in package.rglob("*.py") if {"pinocchio", "pin"} & set(imported_roots(p))
    }
    assert not offenders, offenders
