"""What `velkin` loads at start: help without numpy, numba or rclpy; each command only what it uses (checked through
sys.modules of a fresh interpreter); the cyclic collector's state as the caller had it."""

import gc
import json
import os
import subprocess
import sys

import pytest

from velkin_nodes.cli import COMMANDS, main

HEAVY = ("numpy", "numba", "llvmlite", "rclpy", "matplotlib", "dask", "distributed", "mujoco", "rosbags", "mcap")
BAG = os.path.join(os.path.dirname(__file__), "..", "bags", "sample_ur5e")
Q = "0.3,-1.2,1.1,-0.6,0.5,0.4"


def loaded_by(*argv):
    """(exit status, stdout, the modules a fresh interpreter has loaded after `velkin ARGV`)."""
    code = (
        "import contextlib, io, json, sys\n"
        "from velkin_nodes.cli import main\n"
        "out = io.StringIO()\n"
        "with contextlib.redirect_stdout(out):\n"
        "    try:\n"
        "        status = main(sys.argv[1:])\n"
        "    except SystemExit as e:\n"
        "        status = e.code\n"
        "print(json.dumps({'status': status, 'out': out.getvalue(), 'modules': sorted(sys.modules)}))\n"
    )
    done = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    return result["status"], result["out"], set(result["modules"])


def roots(modules, wanted):
    return sorted({m.split(".")[0] for m in modules} & set(wanted))


@pytest.mark.parametrize("argv", [["--help"]] + [[c, "--help"] for c in COMMANDS], ids=lambda a: " ".join(a))
def test_help_loads_no_numpy_numba_or_ros(argv):
    status, out, modules = loaded_by(*argv)
    assert status == 0 and out.startswith("usage: velkin")
    assert roots(modules, HEAVY) == []


def test_the_top_help_lists_every_command():
    _, out, _ = loaded_by("--help")
    assert all(f"    {c}" in out for c in COMMANDS)


@pytest.mark.parametrize(
    "argv, unused",
    [
        (["jacobian", "--robot", "ur5e", "--q", Q], ("velkin_core.dynamics", "velkin_core.resolver")),
        (["fk", "--robot", "ur5e", "--q", Q], ("velkin_core.dynamics", "velkin_core.singularity")),
        (["torque", "--robot", "ur5e", "--q", Q], ("velkin_core.dynamics", "velkin_core.singularity")),
        (["torque", "--robot", "ur5e", "--q", Q, "--gravity"], ("velkin_core.resolver", "velkin_core.singularity")),
        (["resolve", "--robot", "ur5e", "--q", Q, "--twist", "0.05,0,0,0,0,0.1"], ("velkin_core.dynamics",)),
        (["trajectory", "--q0", "0", "--qf", "90", "--duration", "2"], ("velkin_core.kinematics", "ruckig")),
    ],
    ids=lambda a: a[0] if isinstance(a, list) else None,
)
def test_a_one_shot_command_loads_no_ros_plotting_or_dask_and_not_the_parts_it_does_not_use(argv, unused):
    status, out, modules = loaded_by(*argv)
    assert status == 0 and out
    assert roots(modules, ("rclpy", "matplotlib", "dask", "distributed", "mujoco", "rosbags", "mcap")) == []
    assert [m for m in unused if m in modules] == []


def test_analyze_of_one_bag_loads_no_rclpy_no_dask_and_no_plotting_without_out():
    status, out, modules = loaded_by("analyze", BAG, "--robot", "ur5e", "--json", "--quiet")
    assert status == 0 and json.loads(out)["samples"] > 0
    assert roots(modules, ("rclpy", "matplotlib", "dask", "distributed", "mujoco")) == []


@pytest.mark.parametrize(
    "argv, status",
    [
        (["jacobian", "--robot", "ur5e", "--q", Q], 0),
        (["jacobian", "--robot", "ur5e", "--q", "1,2"], 2),
        (["bag", "info", BAG, "--json"], 0),
        (["analyze", BAG, "--robot", "ur5e", "--json", "--quiet"], 0),
    ],
)
def test_main_returns_with_the_collector_as_the_caller_had_it(capsys, argv, status):
    for enabled in (True, False):
        (gc.enable if enabled else gc.disable)()
        try:
            assert main(argv) == status
            assert gc.isenabled() is enabled
        finally:
            gc.enable()
    capsys.readouterr()


def test_help_returns_with_the_collector_enabled(capsys):
    with pytest.raises(SystemExit):
        main(["jacobian", "--help"])
    assert gc.isenabled()
    assert "--robot" in capsys.readouterr().out


def program(*argv):
    """`velkin ARGV` as its own process (python -m velkin_nodes.cli): (exit status, stdout, stderr)."""
    done = subprocess.run([sys.executable, "-m", "velkin_nodes.cli", *argv], capture_output=True, text=True, timeout=600)
    return done.returncode, done.stdout, done.stderr


def test_a_one_shot_program_leaves_with_its_whole_output_and_its_status():
    status, out, err = program("trajectory", "--q0", "0,10", "--qf", "90,-30", "--max-velocity", "100",
                               "--max-acceleration", "200", "--max-jerk", "900", "--profile", "jerk_limited", "--json")
    assert status == 0 and err == ""  # ruckig's planner too goes without a word
    doc = json.loads(out)
    assert doc["positions"][-1] == pytest.approx([90.0, -30.0], abs=1e-6)
    status, out, err = program("jacobian", "--robot", "ur5e", "--q", "1,2")
    assert status == 2 and out == "" and err.startswith("velkin jacobian: error: --q: expected 6 values")


def test_the_reindex_help_names_the_backup_file_reindex_keeps():
    from velkin_msgs_adapters.bag_reindex import BACKUP_SUFFIX

    status, out, _ = loaded_by("bag", "reindex", "--help")
    assert status == 0 and f"FILE{BACKUP_SUFFIX}" in out.replace("\n", " ").replace("  ", " ")


def test_analyze_of_one_bag_leaves_its_report_and_plots_whole(tmp_path, capsys):
    status, out, err = program("analyze", BAG, "--robot", "ur5e", "--out", str(tmp_path / "leaving"), "--quiet")
    assert status == 0, err
    assert main(["analyze", BAG, "--robot", "ur5e", "--out", str(tmp_path / "returning"), "--quiet"]) == 0
    capsys.readouterr()
    left, returned = tmp_path / "leaving", tmp_path / "returning"
    assert sorted(p.name for p in left.iterdir()) == sorted(p.name for p in returned.iterdir())
    assert (left / "report.md").read_text() == (returned / "report.md").read_text().replace("returning", "leaving")
    for png in left.glob("*.png"):
        assert png.read_bytes().endswith(b"IEND\xaeB`\x82")  # a PNG's closing chunk: the file was written out
