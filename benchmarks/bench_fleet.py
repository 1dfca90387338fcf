"""Fleet analysis speed: `velkin analyze` over many bags on Dask against the single-process analysis, same run.

    python benchmarks/bench_fleet.py [--quick] [--workers N] [--keep DIR]

Bags are UR5e JointState recordings written by velkin's BagWriter (bench_analyze.write_bag: 500 Hz, positions,
velocities and efforts, the wrist passing q5 = 0 every 20 s). Two measurements, each the median of 3 runs:

- throughput: 8 bags x 300,000 messages (--quick: 8 x 30,000). Baseline: the single-process analysis, every bag
  in turn in this process (analysis.bag.analyse_bag, what `velkin analyze BAG` runs). Fleet:
  fleet.analyse_fleet on a LocalCluster of --workers (2) worker processes, started and warmed up beforehand
  (its start-up is printed on its own). Target: fleet >= 1.7x the baseline's messages/s on this 2-core machine.
- overhead: 200 bags x 1,000 messages (--quick: 40). The same two, the fleet on a LocalCluster of ONE worker, so
  that no parallelism hides the cost: overhead per bag = (fleet time - single-process time) / bags. Target:
  <= 50 ms per bag. The 2-worker time per bag is printed too.

A control runs too: two independent Python processes without Dask, each analysing half of the bags at once (the
best any engine can do on this machine at this moment). The runs are interleaved (single, fleet, control, single,
...) so that the load of a shared machine weighs on both alike,
and the CPU seconds of this process and the workers are printed beside the wall times: equal CPU per message
means the engine adds no work, and a ratio below the target then comes from the machine's other load.
Finally one end-to-end `velkin analyze DIR --robot ur5e --workers N --json --quiet` over the throughput bags in a
subprocess (imports and cluster start-up included), once, for information.
"""

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

from bench_analyze import write_bag

from velkin_core import load_robot
from velkin_nodes.analysis.bag import BagOptions, analyse_bag
from velkin_nodes.analysis.fleet import analyse_fleet, fleet_client

REPEATS = 3


def make_bags(root, count, messages, robot):
    os.makedirs(root, exist_ok=True)
    paths = [os.path.join(root, f"bag{k:03d}") for k in range(count)]
    for p in paths:
        write_bag(p, messages, robot)
    return paths


def interleaved(client, **runs):
    """{name: (median wall s, median CPU s)} of each run, the runs interleaved REPEATS times so that a change in the
    machine's load affects them alike. CPU: this process's plus the workers' (their time.process_time)."""
    times = {name: [] for name in runs}
    for _ in range(REPEATS):
        for name, fn in runs.items():
            cpu0 = time.process_time() + sum(client.run(time.process_time).values())
            t0 = time.perf_counter()
            fn()
            wall = time.perf_counter() - t0
            cpu = time.process_time() + sum(client.run(time.process_time).values()) - cpu0
            times[name].append((wall, cpu))
    return {name: tuple(statistics.median(x) for x in zip(*v)) for name, v in times.items()}


def single_process(paths, robot):
    for p in paths:
        analyse_bag(p, robot, BagOptions())


_CHILD = """
import sys, time
from velkin_core import load_robot
from velkin_nodes.analysis.bag import BagOptions, analyse_bag
robot = load_robot("ur5e")
print("ready", flush=True)
sys.stdin.readline()
t0 = time.perf_counter()
for p in sys.argv[1:]:
    analyse_bag(p, robot, BagOptions())
print(time.perf_counter() - t0, flush=True)
"""


def two_processes(paths):
    """The control: two independent Python processes (no Dask), each analysing half of the bags, started together
    once both have imported velkin. Returns the wall time of the slower one: the machine's own parallel capacity."""
    children = [
        subprocess.Popen([sys.executable, "-c", _CHILD, *half], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        for half in (paths[0::2], paths[1::2])
    ]
    for c in children:
        assert c.stdout.readline().strip() == "ready"
    t0 = time.perf_counter()
    for c in children:
        c.stdin.write("go\n")
        c.stdin.flush()
    for c in children:
        c.stdout.readline()
        assert c.wait() == 0
    return time.perf_counter() - t0


def fleet(paths, robot, client):
    rows = analyse_fleet(paths, robot, BagOptions(), client)
    failed = [r for r in rows if "error" in r]
    assert not failed, failed[0]


def started(workers):
    """fleet_client(workers) (the LocalCluster `velkin analyze --workers` starts), entered: (context, client, start-up s)."""
    t0 = time.perf_counter()
    context = fleet_client(workers)
    client = context.__enter__()
    client.wait_for_workers(workers)
    return context, client, time.perf_counter() - t0


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="8 x 30,000 and 40 x 1,000 messages (smoke test)")
    ap.add_argument("--workers", type=int, default=2, help="worker processes of the throughput run (default 2)")
    ap.add_argument("--keep", metavar="DIR", help="write the bags to DIR and keep them")
    a = ap.parse_args()
    robot = load_robot("ur5e")
    big_n, small_count = (30_000, 40) if a.quick else (300_000, 200)
    root = a.keep or tempfile.mkdtemp(prefix="velkin-bench-fleet-")
    try:
        t0 = time.perf_counter()
        big = make_bags(os.path.join(root, "big"), 8, big_n, robot)
        small = make_bags(os.path.join(root, "small"), small_count, 1_000, robot)
        print(f"generated 8 x {big_n:,} and {small_count} x 1,000 messages in {time.perf_counter() - t0:.1f} s")
        single_process(big[:1], robot)  # warm this process up (imports, first-call costs) as the workers are

        context, client, startup = started(a.workers)
        try:
            fleet(big[:2], robot, client)  # warm the workers up
            big_runs = interleaved(
                client,
                single=lambda: single_process(big, robot),
                fleet=lambda: fleet(big, robot, client),
                control=lambda: two_processes(big),
            )
            (small_fleet2, _), = interleaved(client, fleet=lambda: fleet(small, robot, client)).values()
        finally:
            context.__exit__(None, None, None)
        total = 8 * big_n
        (t_single, cpu_single), (t_fleet, cpu_fleet) = big_runs["single"], big_runs["fleet"]
        print(f"LocalCluster of {a.workers} workers: started in {startup:.2f} s")
        print(f"throughput, 8 x {big_n:,} messages (median of {REPEATS}, interleaved):")
        print(f"  single process : {t_single:7.2f} s  {total / t_single:10,.0f} msg/s   CPU {cpu_single:6.2f} s")
        print(f"  fleet, {a.workers} workers: {t_fleet:7.2f} s  {total / t_fleet:10,.0f} msg/s   CPU {cpu_fleet:6.2f} s")
        print(f"  ratio          : {t_single / t_fleet:.2f}x   (target >= 1.7x with 2 workers)")
        t_control = big_runs["control"][0]
        print(f"  control: 2 plain processes, no Dask: {t_control:7.2f} s  {total / t_control:10,.0f} msg/s, "
              f"{t_single / t_control:.2f}x: what this machine allows now; the fleet reaches {t_control / t_fleet:.0%} of it")

        context, client, _ = started(1)
        try:
            fleet(small[:4], robot, client)
            small_runs = interleaved(
                client, single=lambda: single_process(small, robot), fleet=lambda: fleet(small, robot, client)
            )
            t_small_single, t_small_fleet1 = small_runs["single"][0], small_runs["fleet"][0]
        finally:
            context.__exit__(None, None, None)
        per_bag = (t_small_fleet1 - t_small_single) / small_count
        print(f"overhead, {small_count} x 1,000 messages (median of {REPEATS}):")
        print(f"  single process : {1e3 * t_small_single / small_count:7.1f} ms per bag")
        print(f"  fleet, 1 worker: {1e3 * t_small_fleet1 / small_count:7.1f} ms per bag")
        print(f"  fleet, {a.workers} workers: {1e3 * small_fleet2 / small_count:7.1f} ms per bag")
        print(f"  overhead       : {1e3 * per_bag:7.1f} ms per bag   (target <= 50 ms)")

        t0 = time.perf_counter()
        cli = [sys.executable, "-m", "velkin_nodes.cli", "analyze", os.path.join(root, "big"), "--robot", "ur5e",
               "--workers", str(a.workers), "--json", "--quiet"]
        proc = subprocess.run(cli, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        assert proc.returncode == 0, proc.stderr
        print(f"end to end, `velkin analyze DIR --workers {a.workers}` (once): {wall:.2f} s, {total / wall:,.0f} msg/s")
        print("load average (1, 5, 15 min): %.2f %.2f %.2f on %d cores; a loaded machine lowers the ratio" % (*os.getloadavg(), os.cpu_count()))
    finally:
        if not a.keep:
            shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()
