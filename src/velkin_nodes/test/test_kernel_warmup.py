"""A node loads its compiled kernels before it subscribes: silently from a warm cache; from a cold one it says,
while it compiles, that it does, and then how long it took (issue 10: no cold start reaches a user unannounced)."""
import os
import shutil
import signal
import subprocess
import sys
import time


NODE = shutil.which("jacobian_server", path=os.path.dirname(sys.executable)) or "jacobian_server"


def run_until_ready(env, ns, timeout=300):
    """Start jacobian_server on the UR5e, wait for its model line (it has warmed up by then), stop it; its stderr."""
    proc = subprocess.Popen([NODE, "--ros-args", "-r", f"__ns:={ns}", "-p", "robot:=ur5e"], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    lines, deadline = [], time.monotonic() + timeout
    try:
        for line in proc.stderr:
            lines.append(line)
            if "robot 'ur5e'" in line or time.monotonic() > deadline:
                break
    finally:
        proc.send_signal(signal.SIGINT)
        rest = proc.communicate(timeout=60)[1]
    assert proc.returncode == 0, "".join(lines) + rest
    return "".join(lines) + rest


def test_cold_cache_compiles_with_notice_then_the_next_start_is_silent(tmp_path, ros_domain_id):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"), ROS_DOMAIN_ID=str(ros_domain_id))
    cold = run_until_ready(env, f"/t{os.getpid()}_warm_a")
    notice = [line for line in cold.splitlines() if "not in the cache: compiling" in line]
    done = [line for line in cold.splitlines() if "compiled in" in line]
    assert len(notice) == 1 and len(done) == 1, cold
    assert cold.index(notice[0]) < cold.index(done[0]) < cold.index("robot 'ur5e'")
    assert any(p.suffix == ".nbi" for p in (tmp_path / "cache").rglob("*"))
    warm = run_until_ready(env, f"/t{os.getpid()}_warm_b")
    assert "kernels" not in warm and "robot 'ur5e'" in warm, warm
