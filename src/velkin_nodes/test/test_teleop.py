"""velkin teleop: the key bindings, and the terminal program driven through a pseudo-terminal."""
import os
import pty
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import TwistStamped

from velkin_nodes.teleop import KeyTeleop


def test_bindings_like_teleop_twist_keyboard():
    t = KeyTeleop(speed=0.2, turn=1.0, key_timeout=0.5)
    t.press("i", 0.0)
    np.testing.assert_allclose(t.twist(0.1), [0.2, 0, 0, 0, 0, 0])
    t.press("j", 0.2)
    np.testing.assert_allclose(t.twist(0.2), [0, 0, 0, 0, 0, 1.0])
    t.press("J", 0.3)  # holonomic: +y
    np.testing.assert_allclose(t.twist(0.3), [0, 0.2, 0, 0, 0, 0])
    t.press("t", 0.4)
    np.testing.assert_allclose(t.twist(0.4), [0, 0, 0.2, 0, 0, 0])
    t.press("a", 0.5)
    np.testing.assert_allclose(t.twist(0.5), [0, 0, 0, 1.0, 0, 0])
    t.press("h", 0.6)
    np.testing.assert_allclose(t.twist(0.6), [0, 0, 0, 0, -1.0, 0])
    t.press("k", 0.7)
    np.testing.assert_allclose(t.twist(0.7), np.zeros(6))


def test_speed_keys_and_timeout():
    t = KeyTeleop(speed=0.1, turn=0.5, key_timeout=0.5, max_speed=0.2)
    t.press("i", 0.0)
    assert "speed" in t.press("q", 0.1)
    assert t.speed == pytest.approx(0.11) and t.turn == pytest.approx(0.55)
    t.press("w", 0.2)
    t.press("e", 0.3)
    assert t.speed == pytest.approx(0.121) and t.turn == pytest.approx(0.605)
    for k in range(20):
        t.press("q", 0.3)
    assert t.speed == 0.2  # capped
    np.testing.assert_allclose(t.twist(0.7), [0.2, 0, 0, 0, 0, 0])  # direction kept by the speed keys
    np.testing.assert_allclose(t.twist(0.81), np.zeros(6))  # expired 0.5 s after the last key
    latched = KeyTeleop(key_timeout=0.0)
    latched.press("i", 0.0)
    assert latched.twist(100.0)[0] == pytest.approx(0.1)


def test_terminal_program_publishes_at_a_steady_rate(harness, ros_domain_id):
    """`velkin teleop` in a pseudo-terminal: 'i' -> +x at the rate, 'k' -> zero, CTRL-C -> exits 0."""
    received = harness.record(TwistStamped, "/arm/twist_cmd")
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain_id))
    velkin = Path(sys.executable).with_name("velkin")
    cmd = [str(velkin)] if velkin.exists() else [sys.executable, "-m", "velkin_nodes.cli"]
    pid, fd = pty.fork()
    if pid == 0:  # child
        os.execvpe(cmd[0], cmd + ["teleop", "--topic", harness.topic("/arm/twist_cmd"), "--frame", "tool0", "--rate", "50",
                                  "--speed", "0.2", "--key-timeout", "0"], env)
    output = b""

    def read_output(timeout):
        nonlocal output
        ready, _, _ = select.select([fd], [], [], timeout)
        if ready:
            try:
                output += os.read(fd, 4096)
            except OSError:
                pass

    try:
        assert harness.spin_until(lambda: (read_output(0) or True) and len(received) >= 5, 15.0), output.decode()
        assert b"teleop_twist_keyboard" in output
        assert all(m.twist.linear.x == 0.0 for m in received)
        os.write(fd, b"i")
        assert harness.spin_until(lambda: received[-1].twist.linear.x == pytest.approx(0.2), 5.0)
        assert received[-1].header.frame_id == "tool0"
        n0 = len(received)
        assert harness.spin_until(lambda: len(received) >= n0 + 50, 20.0)
        # Steady 50 Hz while the key is held (latched), by the messages' own stamps: the typical interval between two
        # (a loaded machine may delay some ticks, not the rate the node keeps).
        stamps = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in received[n0:]]
        assert all(m.twist.linear.x == pytest.approx(0.2) for m in received[n0:])
        assert 0.015 <= float(np.median(np.diff(stamps))) <= 0.025, np.diff(stamps)
        os.write(fd, b"k")
        assert harness.spin_until(lambda: received[-1].twist.linear.x == 0.0, 5.0)
        os.write(fd, b"\x03")  # CTRL-C through the terminal
        deadline = time.monotonic() + 60  # against a hang only
        status = None
        while time.monotonic() < deadline:
            read_output(0.05)
            done, status = os.waitpid(pid, os.WNOHANG)
            if done:
                break
        assert done, "velkin teleop did not exit on CTRL-C"
        assert os.waitstatus_to_exitcode(status) == 0, output.decode()
    finally:
        try:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
        except (ProcessLookupError, ChildProcessError):
            pass
        os.close(fd)


def test_not_a_terminal_is_an_error():
    velkin = Path(sys.executable).with_name("velkin")
    cmd = [str(velkin)] if velkin.exists() else [sys.executable, "-m", "velkin_nodes.cli"]
    run = subprocess.run(cmd + ["teleop"], stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=60)
    assert run.returncode == 2 and "terminal" in run.stderr
