"""Start-up of the `velkin` command line, where users meet it: each command's wall time (process start to exit)
against a script doing the same, measured in the same run, rounds interleaved, medians.

    python benchmarks/bench_cli.py [--rounds 5] [--messages 300000] [--quick]

- help: ``velkin --help`` and ``velkin CMD --help`` of every command against ``python -c "import argparse"``
  (issue 20: <= 3x);
- one-shot: ``velkin jacobian|fk|torque --robot ur5e.urdf --q Q`` (velkin_core's ur5e.urdf) against a Pinocchio
  script computing the same from the same file, its URDF parse included: the frame Jacobian of tool0 and its
  singular values; the pose of tool0; J^T F + g(q) (issue 20: <= 1.5x). These programs interpret their kernels
  (velkin_core.jit.interpret_kernels: numba is not imported);
- analyze: ``velkin analyze BAG --robot ur5e --json --quiet`` (a subprocess: start-up included) on a bag of
  300,000 JointState messages (bench_analyze's) against the plain rosbags read loop over it as a script
  (rosbags_loop.py, a subprocess too: start-up included, as both are end to end), as the script's time over velkin's
  (issue 20: >= 5x); the same loop in this process (no start-up) is printed beside it; median of 3 rounds.

Each ratio is the median of velkin's times over the median of the baseline's. The CPU time of each median run is
printed too: on a loaded machine it moves less than the wall time.
"""

import argparse
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

from velkin_nodes.cli import COMMANDS

HERE = os.path.dirname(os.path.abspath(__file__))
URDF = os.path.join(HERE, "..", "src", "velkin_core", "velkin_core", "robots", "ur5e.urdf")
Q = "0.3,-1.2,1.1,-0.6,0.5,0.4"
WRENCH = "0,0,-10,0,0,0"

# The Pinocchio scripts: the model parsed from the URDF, then the command's quantity, printed.
_PINOCCHIO = (
    "import sys\nimport numpy as np\nimport pinocchio as pin\n"
    "model = pin.buildModelFromUrdf(sys.argv[1])\ndata = model.createData()\n"
    "q = np.array([float(v) for v in sys.argv[2].split(',')])\ntool = model.getFrameId('tool0')\n"
)
_JACOBIAN = "J = pin.computeFrameJacobian(model, data, q, tool, pin.LOCAL_WORLD_ALIGNED)\n"
PINOCCHIO = {
    "jacobian": _PINOCCHIO + _JACOBIAN + "print(J, np.linalg.svd(J, compute_uv=False))\n",
    "fk": _PINOCCHIO + "pin.framesForwardKinematics(model, data, q)\nprint(data.oMf[tool].homogeneous)\n",
    "torque": _PINOCCHIO + _JACOBIAN + "F = np.array([float(v) for v in sys.argv[3].split(',')])\n"
    "print(J.T @ F + pin.computeGeneralizedGravity(model, data, q))\n",
}


def velkin_command():
    """The console script `velkin` beside this interpreter (what a user runs), else ``python -m velkin_nodes.cli``."""
    exe = os.path.join(os.path.dirname(sys.executable), "velkin")
    return [exe] if os.path.exists(exe) else [sys.executable, "-m", "velkin_nodes.cli"]


def timed(cmd):
    """(wall s, CPU s) of one run of ``cmd`` (its output discarded; a failure raises)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)


def medians(runs):
    """{name: (median wall, median CPU)} of {name: [(wall, CPU), ...]}."""
    return {k: (statistics.median(w for w, _ in v), statistics.median(c for _, c in v)) for k, v in runs.items()}


def interleaved(cases, rounds):
    """{name: (median wall, median CPU)} of the commands ``cases`` ({name: argv}), each run once per round."""
    runs = {k: [] for k in cases}
    for _ in range(rounds):
        for k, cmd in cases.items():
            runs[k].append(timed(cmd))
    return medians(runs)


def report(title, rows, target):
    """Rows (label, (wall, CPU), (baseline wall, CPU)) as a table with the ratios."""
    print(f"{title} (target {target}); load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs")
    print(f"  {'':40} {'wall s':>7} {'CPU s':>6} {'baseline wall s':>16} {'CPU s':>6} {'ratio':>6}")
    for label, (w, c), (bw, bc) in rows:
        print(f"  {label:40} {w:>7.3f} {c:>6.3f} {bw:>16.3f} {bc:>6.3f} {w / bw:>5.2f}x")


def bench_help(velkin, rounds):
    cases = {"bare": [sys.executable, "-c", "import argparse"], "velkin --help": velkin + ["--help"]}
    cases.update({f"velkin {c} --help": velkin + [c, "--help"] for c in COMMANDS})
    m = interleaved(cases, rounds)
    report(f"help, median of {rounds}, against python -c 'import argparse'", [(k, m[k], m["bare"]) for k in cases if k != "bare"], "<= 3x")


def bench_one_shot(velkin, rounds):
    args = {"jacobian": ["--q", Q], "fk": ["--q", Q], "torque": ["--q", Q, "--wrench", WRENCH, "--gravity"]}
    cases = {}
    for name, extra in args.items():
        cases[f"velkin {name}"] = velkin + [name, "--robot", URDF] + extra
        cases[f"pinocchio {name}"] = [sys.executable, "-c", PINOCCHIO[name], URDF, Q, WRENCH]
    m = interleaved(cases, rounds)
    rows = [(f"velkin {n} --robot ur5e.urdf", m[f"velkin {n}"], m[f"pinocchio {n}"]) for n in args]
    report(f"one-shot commands, median of {rounds}, against a Pinocchio script (URDF parse included)", rows, "<= 1.5x")


def bench_analyze_command(velkin, messages, rounds):
    sys.path.insert(0, HERE)
    from bench_analyze import write_bag
    from rosbags_loop import read_loop

    from velkin_core import load_robot

    robot = load_robot("ur5e")
    tmp = tempfile.mkdtemp(prefix="velkin-bench-cli-")
    try:
        bag = os.path.join(tmp, "bag")
        write_bag(bag, messages, robot)
        runs = {"velkin": [], "script": [], "loop": []}
        script = [sys.executable, os.path.join(HERE, "rosbags_loop.py"), bag, *robot.joint_names]
        for _ in range(rounds):
            runs["velkin"].append(timed(velkin + ["analyze", bag, "--robot", "ur5e", "--json", "--quiet"]))
            runs["script"].append(timed(script))
            wall, cpu, count, _ = read_loop(bag, robot.joint_names)
            assert count == messages, count
            runs["loop"].append((wall, cpu))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    m = medians(runs)
    (w, c), (sw, sc), (lw, lc) = m["velkin"], m["script"], m["loop"]
    print(f"analyze, {messages:,} JointState messages, median of {rounds} (target >= 5x); load average {os.getloadavg()[0]:.2f}")
    print(f"  velkin analyze (subprocess, start-up included):      {w:.2f} s wall, {c:.2f} s CPU")
    print(f"  rosbags read loop script (subprocess, start-up too): {sw:.2f} s wall, {sc:.2f} s CPU")
    print(f"  the same loop in this process (no start-up):         {lw:.2f} s wall, {lc:.2f} s CPU")
    print(f"  analyze vs the read loop script: {sw / w:.1f}x wall, {sc / c:.1f}x per CPU s; vs the loop in process {lw / w:.1f}x wall")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rounds", type=int, default=5, help="rounds of the start-up commands (default: %(default)s)")
    ap.add_argument("--messages", type=int, default=300_000, help="JointState messages of the analyze bag (default: %(default)s)")
    ap.add_argument("--quick", action="store_true", help="3 rounds, a 50,000-message bag, one analyze round (a smoke test)")
    args = ap.parse_args()
    rounds, messages, analyze_rounds = (3, 50_000, 1) if args.quick else (args.rounds, args.messages, 3)
    velkin = velkin_command()
    bench_help(velkin, rounds)
    bench_one_shot(velkin, rounds)
    bench_analyze_command(velkin, messages, analyze_rounds)


if __name__ == "__main__":
    main()
