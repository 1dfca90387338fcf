"""Interpreted kernels (velkin_core.jit.interpret_kernels): the one-shot programs `velkin jacobian|fk|torque` run the
kernels as plain Python, without numba, and print byte for byte what the compiled kernels print; the core's results
are the same to the bit at many configurations, singular ones included."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from velkin_core import jacobian, load_robot
from velkin_core.jit import interpret_kernels
from velkin_nodes.cli import main

URDF = os.path.join(os.path.dirname(__file__), "..", "src", "velkin_core", "velkin_core", "robots", "ur5e.urdf")
ROBOTS = ("ur5e", "panda", "planar2r", "stanford", "scara", URDF)  # stanford and scara have a prismatic joint
Q = "0.3,-1.2,1.1,-0.6,0.0,0.4"  # q5 = 0: the UR5e's wrist singularity


def program(*argv):
    """`velkin ARGV` as its own process: (stdout, the import-time log, which names every module it imports)."""
    done = subprocess.run([sys.executable, "-X", "importtime", "-m", "velkin_nodes.cli", *argv], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout, done.stderr


@pytest.mark.parametrize(
    "argv",
    [
        ["jacobian", "--robot", URDF, "--q", Q, "--json"],
        ["jacobian", "--robot", "panda", "--q", "0.1,-0.4,0.2,-1.9,0.3,1.6,0.5", "--frame", "tool"],
        ["fk", "--robot", "stanford", "--q", "0.2,-0.7,0.35,0.1,0.9,-0.3", "--json"],
        ["torque", "--robot", URDF, "--q", Q, "--wrench", "1,-2,3,0.1,-0.2,0.3", "--gravity", "--json"],
        ["torque", "--robot", "panda", "--q", "0.1,-0.4,0.2,-1.9,0.3,1.6,0.5", "--wrench", "0,0,-10,0,0,1", "--frame", "tool"],
    ],
    ids=lambda a: " ".join(a[:3]),
)
def test_a_one_shot_program_interprets_its_kernels_and_prints_what_compiled_kernels_print(argv, capsys):
    out, imports = program(*argv)
    assert main(argv) == 0  # in this process, whose kernels are compiled
    assert out == capsys.readouterr().out
    imported = {line.rsplit("|", 1)[-1].strip().split(".")[0] for line in imports.splitlines() if line.startswith("import time:")}
    assert "numpy" in imported and "numba" not in imported and "llvmlite" not in imported


def evaluate(robot, Q):
    """Every quantity of the one-shot commands at each configuration of Q, as the bytes of its float64 values."""
    from velkin_core import fk
    from velkin_core.dynamics import gravity_torques, rnea
    from velkin_core.singularity import SingularityAnalyzer
    from velkin_core.statics import joint_torques

    analyzer, F = SingularityAnalyzer(robot), np.array([1.0, -2.0, 3.0, 0.1, -0.2, 0.3])
    out = []
    for q in Q:
        values = [m for f in ("base", "tool", "space") for m in jacobian(robot, q, frame=f, with_pose=True)]
        values += [fk(robot, q), joint_torques(robot, q, F), joint_torques(robot, q, F, frame="tool")]
        if all(j.inertial is not None for j in robot.joints):
            values += [gravity_torques(robot, q), rnea(robot, q, np.cos(q), np.sin(q))]
        a = analyzer.analyze(q)
        values += [a.metrics.singular_values, np.float64(a.metrics.sigma_min), np.float64(a.metrics.manipulability)]
        out.append([np.asarray(v, dtype=np.float64).tobytes().hex() for v in values] + [a.kind or "", list(a.classes)])
    return out


SCRIPT = (
    "import json, sys\n"
    "sys.path.insert(0, sys.argv[1])\n"
    "from velkin_core.jit import interpret_kernels\n"
    "assert interpret_kernels()\n"
    "from test_interpreted_kernels import results\n"
    "print(json.dumps({name: results(name) for name in sys.argv[2:]}))\n"
    "assert 'numba' not in sys.modules\n"
)


def configurations(robot, count=12):
    """Seeded configurations within the limits, plus the zero configuration (singular for most arms)."""
    lo = np.maximum([j.limits.lower for j in robot.joints], -np.pi)
    hi = np.minimum([j.limits.upper for j in robot.joints], np.pi)
    return np.vstack([np.zeros(robot.n), np.random.default_rng(7).uniform(lo, hi, (count, robot.n))])


def results(name):
    """``evaluate`` of the robot ``name`` at its ``configurations``."""
    robot = load_robot(name)
    return evaluate(robot, configurations(robot))


def test_interpreted_kernels_give_the_compiled_results_to_the_bit():
    here = os.path.dirname(os.path.abspath(__file__))
    done = subprocess.run([sys.executable, "-c", SCRIPT, here, *ROBOTS], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    interpreted = json.loads(done.stdout)
    for name in ROBOTS:
        compiled = results(name)
        assert len(compiled) == 13
        assert interpreted[name] == compiled, name


def test_kernels_compiled_in_a_process_stay_compiled():
    jacobian(load_robot("ur5e"), np.zeros(6))
    assert interpret_kernels() is False
