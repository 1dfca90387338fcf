"""`velkin analyze` over several bags: a fleet job on a real Dask cluster, bag by bag equal to single-bag runs.

Seven bags, written by velkin's BagWriter and by rosbags, in nested directories: five analysable (the robot
from their recorded /robot_description; one of 35,000 samples with 4 KiB zeroed inside a chunk), one corrupt, one
without a robot description. The cluster is a real
LocalCluster of two worker processes, or a scheduler and workers started with the `dask` command line.
"""

import io
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from contextlib import redirect_stderr, redirect_stdout

import numpy as np
import pytest
from mcap.reader import make_reader
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

import velkin_core
from velkin_core import load_robot
from velkin_msgs_adapters.bag_writer import BagWriter
from velkin_msgs_adapters.joint_state import arrays_to_joint_state
from velkin_nodes.analysis.bag_paths import expand_bag_arguments
from velkin_nodes.cli import main

TS = get_typestore(Stores.ROS2_JAZZY)
UR5E = load_robot("ur5e")
NAMES = list(UR5E.joint_names)
URDF = open(os.path.join(os.path.dirname(velkin_core.__file__), "robots", "ur5e.urdf")).read()
T0_NS = 1_700_000_000_000_000_000
DASK = os.path.join(os.path.dirname(sys.executable), "dask")
ROW_KEYS = (
    "robot",
    "samples",
    "duration",
    "manipulability_min",
    "t_manipulability_min",
    "sigma_min_min",
    "t_sigma_min_min",
    "condition_number_max",
    "near_singular_intervals",
    "joint_velocity_max",
    "joint_topic",
    "skipped_messages",
    "skipped",
    "lost_bytes",
)
DAMAGED_SAMPLES = 35_000


def motion(N, wrist_from, wrist_to, T=3.0):
    """Header stamps (ns), q, qdot: a UR5e whose q5 (wrist_2) sweeps wrist_from .. wrist_to, the shoulder swaying."""
    t = np.linspace(0.0, T, N)
    q = np.tile([0.3, -1.2, 1.1, -0.6, 0.0, 0.4], (N, 1))
    q[:, 4] = np.linspace(wrist_from, wrist_to, N)
    q[:, 0] += 0.1 * np.sin(t)
    qdot = np.zeros_like(q)
    qdot[:, 4] = (wrist_to - wrist_from) / T
    qdot[:, 0] = 0.1 * np.cos(t)
    return T0_NS + np.round(t * 1e9).astype(np.int64), q, qdot


def velkin_bag(path, N, wrist_from, wrist_to, description=True, max_bag_size=None):
    stamps, q, qdot = motion(N, wrist_from, wrist_to)
    with BagWriter(path, max_bag_size=max_bag_size) as w:
        if description:
            from std_msgs.msg import String

            w.add_topic("/robot_description", "std_msgs/msg/String")
            w.write("/robot_description", String(data=URDF), int(stamps[0]) - 1_000_000)
        w.add_topic("/joint_states", "sensor_msgs/msg/JointState")
        for ns, qi, qdi in zip(stamps, q, qdot):
            w.write("/joint_states", arrays_to_joint_state(NAMES, qi, qdi, stamp=int(ns)), int(ns) + 2_000_000)
    return str(path)


def rosbags_bag(path, N, wrist_from, wrist_to, description=True):
    stamps, q, qdot = motion(N, wrist_from, wrist_to)
    Time, Header, JointState = (TS.types[k] for k in ("builtin_interfaces/msg/Time", "std_msgs/msg/Header", "sensor_msgs/msg/JointState"))
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        if description:
            conn = w.add_connection("/robot_description", "std_msgs/msg/String", typestore=TS)
            w.write(conn, int(stamps[0]), TS.serialize_cdr(TS.types["std_msgs/msg/String"](data=URDF), "std_msgs/msg/String"))
        conn = w.add_connection("/joint_states", "sensor_msgs/msg/JointState", typestore=TS)
        for ns, qi, qdi in zip(stamps, q, qdot):
            header = Header(stamp=Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000)), frame_id="")
            msg = JointState(header=header, name=NAMES, position=qi, velocity=qdi, effort=np.zeros(0))
            w.write(conn, int(ns) + 3_000_000, TS.serialize_cdr(msg, "sensor_msgs/msg/JointState"))
    return str(path)


def zero_4kib_in_a_chunk(bag):
    """Zero 4 KiB inside the chunk in the middle of the bag's .mcap file; returns the messages that chunk held."""
    [path] = list(bag.glob("*.mcap"))
    with open(path, "rb") as f:
        reader = make_reader(f)
        chunks = reader.get_summary().chunk_indexes
        times = [m.log_time for _, _, m in reader.iter_messages()]
    chunk = chunks[len(chunks) // 2]
    data = bytearray(path.read_bytes())
    middle = chunk.chunk_start_offset + chunk.chunk_length // 2
    data[middle - 2048:middle + 2048] = bytes(4096)
    path.write_bytes(bytes(data))
    return sum(chunk.message_start_time <= t <= chunk.message_end_time for t in times)


@pytest.fixture(scope="module")
def fleet(tmp_path_factory):
    """root/ holding seven bags; ``good`` the five analysable ones (``damaged`` among them)."""
    root = tmp_path_factory.mktemp("fleet")
    (root / "shift2").mkdir()
    good = [
        velkin_bag(root / "arm1", 1500, -0.35, 0.45),  # through the wrist singularity
        velkin_bag(root / "arm2", 1200, 0.2, 0.9, max_bag_size=60_000),  # split into several .mcap files
        rosbags_bag(root / "shift2" / "arm3", 900, -0.6, -0.02),
    ]
    rosbags_bag(root / "tmp_loose", 600, 0.05, 0.5)
    loose = root / "shift2" / "arm4.mcap"  # a lone .mcap file, not a bag directory
    os.replace(next((root / "tmp_loose").glob("*.mcap")), loose)
    for f in (root / "tmp_loose").iterdir():
        f.unlink()
    (root / "tmp_loose").rmdir()
    good.append(str(loose))
    damaged = velkin_bag(root / "damaged", DAMAGED_SAMPLES, 0.3, 0.8)
    good.append(damaged)
    in_damaged_chunk = zero_4kib_in_a_chunk(root / "damaged")
    corrupt = root / "shift2" / "corrupt"
    corrupt.mkdir()
    (corrupt / "corrupt_0.mcap").write_bytes(b"\x89MCAP0\r\n" + os.urandom(4000))
    nodesc = rosbags_bag(root / "nodesc", 300, 0.1, 0.2, description=False)
    return {"root": str(root), "good": good, "corrupt": str(corrupt), "nodesc": nodesc, "damaged": damaged,
            "in_damaged_chunk": in_damaged_chunk}


def analyse(capsys, *argv):
    code = main(["analyze", *map(str, argv)])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def singles(fleet):
    """Single-bag `velkin analyze BAG --json` of every bag, in this process: {path: its JSON, or its error line}."""
    results = {}
    for path in fleet["good"] + [fleet["corrupt"], fleet["nodesc"]]:
        stdout, stderr = io.StringIO(), io.StringIO()
        with redirect_stdout(stdout), redirect_stderr(stderr):
            code = main(["analyze", path, "--json", "--quiet"])
        if code == 0:
            results[path] = json.loads(stdout.getvalue())
        else:
            assert code == 2
            results[path] = stderr.getvalue().strip().removeprefix("velkin analyze: error: ")
    return results


def check_rows_equal_singles(d, fleet, singles):
    """Every bag of the fleet JSON equals its single-bag analysis: the values, or the error."""
    rows = {b["path"]: b for b in d["bags"]}
    assert sorted(rows) == sorted(fleet["good"] + [fleet["corrupt"], fleet["nodesc"]])
    for path, single in singles.items():
        if isinstance(single, str):
            assert rows[path]["error"] == single
            continue
        assert "error" not in rows[path], rows[path]
        for key in ROW_KEYS:
            assert rows[path][key] == single[key], (path, key)
        assert rows[path]["near_singular_interval_count"] == single["near_singular_interval_count"]
    assert d["totals"]["bags"] == 7 and d["totals"]["failed"] == 2
    damaged = singles[fleet["damaged"]]
    assert damaged["skipped_messages"] == fleet["in_damaged_chunk"] > 0  # the damaged chunk, and only it
    assert damaged["samples"] + damaged["skipped_messages"] == DAMAGED_SAMPLES
    assert d["totals"]["samples"] == sum(singles[p]["samples"] for p in fleet["good"])
    assert d["totals"]["samples"] == 1500 + 1200 + 900 + 600 + DAMAGED_SAMPLES - damaged["skipped_messages"]


def test_bag_arguments_expand_directories_globs_and_files(fleet):
    root = fleet["root"]
    everything = expand_bag_arguments([root])
    assert sorted(everything) == sorted(fleet["good"] + [fleet["corrupt"], fleet["nodesc"]])
    assert expand_bag_arguments([fleet["good"][1]]) == [fleet["good"][1]]  # a split bag is one bag
    assert expand_bag_arguments([os.path.join(root, "shift2", "*")]) == sorted(
        [fleet["good"][2], fleet["good"][3], fleet["corrupt"]]
    )
    assert sorted(expand_bag_arguments([root + "/**/*.mcap"])) == sorted(everything)  # splits stand for their bag
    assert expand_bag_arguments([fleet["good"][0], root + "/arm1/", fleet["good"][0]]) == [fleet["good"][0]]
    with pytest.raises(velkin_core.errors.VelkinError, match="matches no file"):
        expand_bag_arguments([root + "/nothing*"])


def test_single_bag_runs_in_process_without_dask_and_reads_the_recorded_robot(fleet, singles):
    script = (
        "import sys; from velkin_nodes.cli import main; code = main(['analyze', sys.argv[1], '--json']); "
        "assert 'dask' not in sys.modules and 'distributed' not in sys.modules, 'dask imported'; sys.exit(code)"
    )
    proc = subprocess.run([sys.executable, "-c", script, fleet["good"][0]], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    d = json.loads(proc.stdout)
    assert d["robot_source"] == "/robot_description topic" and d["robot"] == "ur5e"
    with_robot = singles[fleet["good"][0]]
    assert d["near_singular_intervals"] == with_robot["near_singular_intervals"] and d["samples"] == 1500
    assert "no /robot_description topic" in singles[fleet["nodesc"]] and "--robot" in singles[fleet["nodesc"]]
    proc = subprocess.run([sys.executable, "-m", "velkin_nodes.cli", "analyze", fleet["good"][0], "--tip", "no_such_link"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "recorded on /robot_description" in proc.stderr and "no_such_link" in proc.stderr


def test_recorded_robot_equals_the_built_in_one(capsys, fleet, singles):
    code, out, err = analyse(capsys, fleet["good"][0], "--robot", "ur5e", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["robot_source"] == "--robot"
    code, out, _ = analyse(capsys, fleet["good"][0])
    assert code == 0 and "robot ur5e from the bag's /robot_description topic" in out.splitlines()[0]
    recorded = singles[fleet["good"][0]]
    for key in ("samples", "duration", "manipulability_min", "t_manipulability_min", "condition_number_max", "joint_velocity_max"):
        assert d[key] == pytest.approx(recorded[key], rel=1e-6, abs=1e-12), key  # kappa near 5e4 amplifies 1e-16
    np.testing.assert_allclose(d["near_singular_intervals"], recorded["near_singular_intervals"], rtol=1e-12)


@pytest.fixture(scope="module")
def local_run(fleet, tmp_path_factory):
    """One fleet job on a LocalCluster of 2 workers with --json and --out: (exit code, JSON, out dir)."""
    out_dir = tmp_path_factory.mktemp("fleet_out")
    stdout = io.StringIO()
    with redirect_stdout(stdout):
        code = main(["analyze", fleet["root"], "--workers", "2", "--json", "--out", str(out_dir)])
    return code, json.loads(stdout.getvalue()), out_dir


def test_local_cluster_rows_equal_single_bag_runs(fleet, singles, local_run):
    code, d, _ = local_run
    assert code == 1  # two bags failed
    check_rows_equal_singles(d, fleet, singles)
    good = [b for b in d["bags"] if "error" not in b]
    for b in good:
        assert b["robot_source"] == "/robot_description topic" and b["bytes"] > 0
        expected = sum(b - a for a, b in singles[b["path"]]["near_singular_intervals"])
        assert b["near_singular_time"] == pytest.approx(expected, abs=1e-12)
    assert d["totals"]["near_singular_time"] == pytest.approx(sum(b["near_singular_time"] for b in good))
    assert d["totals"]["duration"] == pytest.approx(sum(b["duration"] for b in good))
    damaged = singles[fleet["damaged"]]
    assert d["totals"]["skipped_messages"] == damaged["skipped_messages"] > 0  # the damaged chunk, said in the totals
    hist = d["sigma_min_histogram"]
    assert len(hist["edges"]) == len(hist["counts"]) + 1 and sum(hist["counts"]) == d["totals"]["samples"]


def test_worst_events_and_sigma_histogram_agree_with_the_bags(fleet, singles, local_run):
    _, d, _ = local_run
    events = [
        (e["sigma_min"], path, e["t_sigma_min"])
        for path in fleet["good"]
        for e in singles[path]["near_singular_events"]
    ]
    assert events, "the fixture must cross a singularity"
    expected = sorted(events)[:20]
    assert [(e["sigma_min"], e["bag"], e["t_sigma_min"]) for e in d["worst_events"]] == expected
    assert d["worst_events"][0]["class"] == "wrist"
    edges, counts = np.array(d["sigma_min_histogram"]["edges"]), np.array(d["sigma_min_histogram"]["counts"])
    # the samples below the threshold fall in the bins below it: at least one per near-singular interval
    below = counts[edges[1:] <= 0.05].sum()
    assert below >= len(events)


def test_out_writes_fleet_files_and_one_report_per_bag(capsys, fleet, local_run, tmp_path):
    _, d, out_dir = local_run
    md = (out_dir / "fleet.md").read_text()
    assert json.loads((out_dir / "fleet.json").read_text())["totals"] == d["totals"]
    for name in ("sigma_min_per_bag.png", "sigma_min_distribution.png", "near_singular_time.png"):
        data = (out_dir / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and f"({name})" in md
    reports = sorted(out_dir.glob("bags/*/report.md"))
    assert len(reports) == 5
    for r in reports:
        assert "## Singularities" in r.read_text()
        assert all((r.parent / p).stat().st_size > 1000 for p in ("singularity.png", "joints.png", "tool_path.png"))
        assert f"({r.parent.name}/report.md)" in md or f"(bags/{r.parent.name}/report.md)" in md
    assert "worst near-singular events" in md and "no /robot_description topic" in md
    code, _, err = analyse(capsys, fleet["good"][0], "--out", tmp_path / "single")
    assert code == 0, err
    assert (out_dir / "bags" / "000_arm1" / "report.md").read_text() == (tmp_path / "single" / "report.md").read_text()


def test_readable_table_worst_first_and_progress_on_a_terminal(capsys, fleet, singles, monkeypatch):
    class Terminal(io.StringIO):
        def isatty(self):
            return True

    fake = Terminal()
    monkeypatch.setattr("sys.stderr", fake)
    # --robot: one model, loaded here and sent to the workers; the bag without a description is analysed too
    code = main(["analyze", *fleet["good"], fleet["corrupt"], fleet["nodesc"], "--robot", "ur5e", "--workers", "2"])
    out = capsys.readouterr().out
    assert code == 1
    lines = out.splitlines()
    skipped = singles[fleet["damaged"]]["skipped_messages"]
    assert lines[0].startswith(f"fleet: 7 bags (1 failed), {4500 + DAMAGED_SAMPLES - skipped} samples")
    assert lines[0].endswith(f", {skipped} messages skipped in damaged chunks")
    order = [next(i for i, line in enumerate(lines) if line.startswith(p)) for p in fleet["good"]]
    # arm1 crosses q5 = 0, arm3 ends 0.02 rad from it, arm4 starts 0.05 from it, arm2 stays >= 0.2 away
    assert order[0] < order[2] < order[3] < order[1]
    assert "failed:" in out and fleet["corrupt"] in out.split("failed:")[1]
    assert any(line.startswith(fleet["nodesc"]) for line in lines)
    assert "7/7 bags" in fake.getvalue() and " MB" in fake.getvalue()


def test_worker_killed_mid_job_is_retried_and_the_result_complete(fleet, singles):
    from velkin_nodes.analysis.bag import BagOptions
    from velkin_nodes.analysis.fleet import analyse_fleet, fleet_client

    paths = expand_bag_arguments([fleet["root"]])
    killed = {}
    with fleet_client(2) as client:
        client.wait_for_workers(2)
        pids = client.run(os.getpid)  # worker address -> pid

        def kill_a_busy_worker():
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline and not killed:
                for address, keys in client.processing().items():
                    if keys and address in pids:
                        os.kill(pids[address], signal.SIGKILL)
                        killed[address] = list(keys)
                        return
                time.sleep(0.002)

        killer = threading.Thread(target=kill_a_busy_worker)
        killer.start()
        rows = analyse_fleet(paths, None, BagOptions(), client)
        killer.join()
        assert killed, "no worker was seen processing a task"
        [keys] = killed.values()
        story = client.story(*keys)  # the scheduler's transitions: (who, key, start, finish, recs, stimulus, time)
        for key in keys:
            transitions = [e for e in story if e[0] == "scheduler" and e[1] == key]
            lost = [i for i, e in enumerate(transitions) if e[2] == "processing" and e[5].startswith("handle-worker-cleanup")]
            assert lost, key  # the scheduler took the task back from the dead worker
            assert any(e[3] == "memory" for e in transitions[lost[0]:]), key  # then it was computed on a live one
    d = {"bags": rows, "totals": {"bags": len(rows), "failed": sum("error" in r for r in rows),
                                  "samples": sum(r.get("samples", 0) for r in rows)}}
    check_rows_equal_singles(d, fleet, singles)


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def stop(procs):
    """SIGINT to the dask processes, workers first, as a user's Ctrl-C; killed if one has not exited after 60 s."""
    for p in reversed(procs):
        p.send_signal(signal.SIGINT)
    for p in reversed(procs):
        try:
            p.wait(timeout=60)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def test_scheduler_and_workers_started_from_the_command_line(fleet, singles, tmp_path):
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    local = ["--host", "127.0.0.1", "--no-dashboard", "--dashboard-address", "127.0.0.1:0"]
    env = dict(os.environ, DASK_DISTRIBUTED__NANNY__PRE_SPAWN_ENVIRON="{'MALLOC_TRIM_THRESHOLD_': None}")  # README
    env.pop("MALLOC_TRIM_THRESHOLD_", None)  # a nanny in this process may have set it here (its pre-spawn-environ)
    procs = [
        subprocess.Popen([DASK, "scheduler", "--port", str(port), *local],
                         stdout=subprocess.DEVNULL, stderr=open(tmp_path / "scheduler.log", "w"))
    ]
    try:
        procs.append(subprocess.Popen([DASK, "worker", address, "--nworkers", "2", "--nthreads", "1", *local], env=env,
                                      stdout=subprocess.DEVNULL, stderr=open(tmp_path / "worker.log", "w")))
        velkin = subprocess.run(
            [sys.executable, "-m", "velkin_nodes.cli", "analyze", fleet["root"], "--scheduler", address, "--json"],
            capture_output=True, text=True, timeout=180,
        )
        assert velkin.returncode == 1, velkin.stderr
        check_rows_equal_singles(json.loads(velkin.stdout), fleet, singles)
        from distributed import Client

        with Client(address, timeout=30) as client:
            trim = client.run(os.environ.get, "MALLOC_TRIM_THRESHOLD_")
            assert trim and set(trim.values()) == {None}, trim
    finally:
        stop(procs)


def test_local_cluster_workers_run_without_malloc_trim():
    """Dask's nanny sets MALLOC_TRIM_THRESHOLD_ for its workers, which slows the analysis 1.7x (fleet docstring)."""
    from velkin_nodes.analysis.fleet import fleet_client

    with fleet_client(1) as client:
        assert list(client.run(os.environ.get, "MALLOC_TRIM_THRESHOLD_").values()) == [None]
        assert all(w.startswith("tcp://127.0.0.1:") for w in client.scheduler_info()["workers"])


def test_unreachable_scheduler_and_bad_workers_are_input_errors(capsys, fleet, monkeypatch):
    monkeypatch.setattr("velkin_nodes.analysis.fleet.CONNECT_TIMEOUT", 1.0)
    code, _, err = analyse(capsys, fleet["good"][0], fleet["good"][1], "--workers", "0")
    assert code == 2 and "--workers" in err
    code, _, err = analyse(capsys, fleet["good"][0], fleet["good"][1], "--scheduler", f"tcp://127.0.0.1:{free_port()}")
    assert code == 2 and "--scheduler" in err


def certificate_authority(directory, name):
    """A certificate authority and one certificate it signed for 127.0.0.1 / localhost (for the scheduler, the
    workers and the client alike, as Dask's TLS examples use), as PEM files: (ca.pem, cert.pem, key.pem)."""
    import datetime
    import ipaddress

    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import NameOID

    now = datetime.datetime.now(datetime.timezone.utc)

    def certificate(subject, issuer, public_key, signing_key, ca):
        builder = (x509.CertificateBuilder().subject_name(subject).issuer_name(issuer).public_key(public_key)
                   .serial_number(x509.random_serial_number()).not_valid_before(now - datetime.timedelta(days=1))
                   .not_valid_after(now + datetime.timedelta(days=1))
                   .add_extension(x509.BasicConstraints(ca=ca, path_length=None), critical=True))
        if not ca:
            builder = builder.add_extension(x509.SubjectAlternativeName(
                [x509.DNSName("localhost"), x509.IPAddress(ipaddress.ip_address("127.0.0.1"))]), critical=False)
        return builder.sign(signing_key, hashes.SHA256())

    ca_key, key = ec.generate_private_key(ec.SECP256R1()), ec.generate_private_key(ec.SECP256R1())
    ca_name = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, f"{name} CA")])
    ca = certificate(ca_name, ca_name, ca_key.public_key(), ca_key, True)
    cert = certificate(x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, "127.0.0.1")]), ca_name, key.public_key(), ca_key, False)
    paths = [directory / f"{name}-ca.pem", directory / f"{name}-cert.pem", directory / f"{name}-key.pem"]
    paths[0].write_bytes(ca.public_bytes(serialization.Encoding.PEM))
    paths[1].write_bytes(cert.public_bytes(serialization.Encoding.PEM))
    paths[2].write_bytes(key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                                           serialization.NoEncryption()))
    return [str(p) for p in paths]


def tls_flags(ca, cert, key):
    return ["--tls-ca-file", ca, "--tls-cert", cert, "--tls-key", key]


def test_a_secured_cluster_runs_the_fleet_and_refuses_a_client_without_its_certificate(fleet, singles, tmp_path, capsys):
    """A scheduler and a worker started with Dask's TLS flags: velkin analyze with the cluster's certificates gets
    every bag's row; without certificates it says what is missing; with another authority's it is refused."""
    ours, theirs = certificate_authority(tmp_path, "cluster"), certificate_authority(tmp_path, "stranger")
    port = free_port()
    address = f"tls://127.0.0.1:{port}"
    local = ["--no-dashboard", "--dashboard-address", "127.0.0.1:0"]
    procs = [subprocess.Popen([DASK, "scheduler", "--protocol", "tls", "--host", "127.0.0.1", "--port", str(port),
                               *tls_flags(*ours), *local], stdout=subprocess.DEVNULL, stderr=open(tmp_path / "scheduler.log", "w"))]
    try:
        procs.append(subprocess.Popen([DASK, "worker", address, "--host", "127.0.0.1", "--nworkers", "1", "--nthreads", "1",
                                       *tls_flags(*ours), *local],
                                      stdout=subprocess.DEVNULL, stderr=open(tmp_path / "worker.log", "w")))
        velkin = subprocess.run(
            [sys.executable, "-m", "velkin_nodes.cli", "analyze", fleet["root"], "--scheduler", address, "--json",
             *tls_flags(*ours)], capture_output=True, text=True, timeout=300)
        assert velkin.returncode == 1, velkin.stderr + (tmp_path / "scheduler.log").read_text()
        check_rows_equal_singles(json.loads(velkin.stdout), fleet, singles)

        code, out, err = analyse(capsys, fleet["root"], "--scheduler", address)  # no certificates at all
        assert code == 2 and not out and "--tls-ca-file" in err and "tls://" in err, err
        code, out, err = analyse(capsys, fleet["root"], "--scheduler", address, *tls_flags(*theirs))
        assert code == 2 and not out and "cannot connect" in err, err
        code, out, err = analyse(capsys, fleet["root"], "--scheduler", address, "--tls-ca-file", ours[0])
        assert code == 2 and "--tls-cert" in err, err
        code, out, err = analyse(capsys, fleet["root"], "--scheduler", address, *tls_flags(ours[0], ours[1], str(tmp_path / "nope.pem")))
        assert code == 2 and "--tls-key" in err and "nope.pem" in err, err
        code, out, err = analyse(capsys, fleet["root"], "--scheduler", f"tcp://127.0.0.1:{port}", *tls_flags(*ours))
        assert code == 2 and "--tls-ca-file" in err and "tls://" in err, err
    finally:
        stop(procs)
