"""`colcon build` of ros2_ws builds all three ament_python packages, and the installed executables run.

One build per module, under a temporary directory, so the work tree stays clean.
"""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

WORKSPACE_SRC = Path(__file__).resolve().parents[1] / 'ros2_ws' / 'src'
PACKAGES = ['velkin_core', 'velkin_msgs_adapters', 'velkin_nodes']
NODE_SCRIPTS = ['velkin', 'jacobian_server', 'twist_resolver', 'wrench_to_torque',
                'trajectory_generator', 'bag_recorder', 'sim_arm']


@pytest.fixture(scope='module')
def install(tmp_path_factory):
    """`colcon build` as in `cd ros2_ws && colcon build`, with build, install and log bases in a temporary dir."""
    root = tmp_path_factory.mktemp('colcon')
    colcon = Path(sys.executable).with_name('colcon')
    build = subprocess.run(
        [colcon, '--log-base', root / 'log', 'build',
         '--base-paths', WORKSPACE_SRC,
         '--build-base', root / 'build', '--install-base', root / 'install'],
        cwd=root, capture_output=True, text=True, timeout=1200)  # against a hang only
    assert build.returncode == 0, build.stdout + build.stderr
    return root / 'install'


def kernel_cache(directory):
    return sorted(p.relative_to(directory) for p in Path(directory).rglob("*") if p.suffix in (".nbi", ".nbc"))


def test_the_installed_core_carries_the_kernel_cache(install):
    """Every kernel the source tree has compiled (make setup warms it) is in the installed copy, so that the first
    `ros2 run` after `colcon build` compiles nothing (numba stamps a cache by the source's content, not its path)."""
    (installed,) = install.glob("velkin_core/lib/python*/site-packages/velkin_core")
    source = Path(__file__).resolve().parents[1] / "src" / "velkin_core" / "velkin_core"
    assert kernel_cache(source), "the source tree has no kernel cache: run make setup"
    assert set(kernel_cache(source)) <= set(kernel_cache(installed))


def test_colcon_build_installs_packages_and_cli(install):
    for package in PACKAGES:
        share = install / package / 'share'
        assert (share / 'ament_index' / 'resource_index' / 'packages' / package).is_file()
        assert (share / package / 'package.xml').is_file()
    for script in NODE_SCRIPTS:
        path = install / 'velkin_nodes' / 'lib' / 'velkin_nodes' / script
        assert path.is_file() and os.access(path, os.X_OK), path

    # As a ROS user would: source the overlay, then run the installed executable.
    velkin = install / 'velkin_nodes' / 'lib' / 'velkin_nodes' / 'velkin'
    run = subprocess.run(
        ['bash', '-c', f'source "{install}/setup.bash" && exec "{velkin}" --help'],
        capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stdout + run.stderr
    assert 'usage' in run.stdout.lower()


def test_installed_executable_runs(install, ros_context, ros_domain_id):
    """lib/velkin_nodes/<name> is the file `ros2 run velkin_nodes <name>` runs: source the overlay, run the
    installed jacobian_server and check what it publishes."""
    exe = install / "velkin_nodes" / "lib" / "velkin_nodes" / "jacobian_server"
    assert exe.is_file() and os.access(exe, os.X_OK)
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    proc = subprocess.Popen(["bash", "-c", f'source "{install}/setup.bash" && exec "{exe}" --ros-args -p robot:=planar2r '
                             "-r __node:=installed_server"], env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    node = rclpy.create_node("colcon_probe", context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    got = []
    node.create_subscription(Float64, "/installed_server/manipulability", got.append, 10)
    pub = node.create_publisher(JointState, "joint_states", 10)
    try:
        deadline = time.monotonic() + 180  # only against a hang: a loaded machine may take long to start a process
        while not got and time.monotonic() < deadline and proc.poll() is None:
            pub.publish(JointState(name=["joint1", "joint2"], position=[0.2, 0.7]))
            executor.spin_once(timeout_sec=0.05)
        assert got, proc.stdout.read() if proc.poll() is not None else "no ~/manipulability from the installed node"
        assert got[-1].data == pytest.approx(np.sin(0.7), abs=1e-12)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=60) == 0
        log = proc.stdout.read()
        # The build installed a warm kernel cache: the installed node loads its kernels, it compiles none.
        assert "not in the cache" not in log and "compiled in" not in log, log
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        executor.shutdown()
        node.destroy_node()
