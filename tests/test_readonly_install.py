"""velkin_core installed into a read-only directory (a colcon install, system site-packages) still imports and runs.

The kernels' on-disk cache then goes to the per-user cache directory; when no directory at all can be
written, they compile in memory. The read-only directories are read-only bind mounts in a private
mount namespace (``unshare -m``), so that even root cannot write them.
"""

import os
import pathlib
import shutil
import subprocess
import sys

import numpy as np
import pytest

from velkin_core import jacobian, load_robot

ROOT = pathlib.Path(__file__).resolve().parents[1]
SCRIPT = (
    "import numpy as np, velkin_core;"
    "J = velkin_core.jacobian(velkin_core.load_robot('ur5e'), np.zeros(6));"
    "print(velkin_core.__file__); print(round(float(J[2, 1]), 6))"
)


def _mount_namespace_available():
    if not shutil.which("unshare") or os.geteuid() != 0:
        return False
    return subprocess.run(["unshare", "-m", "true"], capture_output=True).returncode == 0


pytestmark = pytest.mark.skipif(not _mount_namespace_available(), reason="needs root and unshare -m (CI has both)")


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """velkin_core built and installed (not editable) into a fresh directory."""
    target = tmp_path_factory.mktemp("site")
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation", "--target", str(target),
         str(ROOT / "src" / "velkin_core")],
        check=True, capture_output=True,
    )
    return target


def run_read_only(read_only, env, tmp_path):
    """Run SCRIPT with each directory of ``read_only`` bind-mounted read-only; returns the completed process."""
    mounts = " && ".join(f"mount --bind {d} {d} && mount -o remount,bind,ro {d}" for d in read_only)
    command = f"{mounts} && exec {sys.executable} -c \"$VELKIN_SCRIPT\""
    env = {**env, "VELKIN_SCRIPT": SCRIPT, "PATH": os.environ["PATH"]}
    return subprocess.run(["unshare", "-m", "sh", "-c", command], env=env, capture_output=True, text=True, cwd=tmp_path, timeout=300)


def cache_files(directory):
    return sorted(p.name for p in pathlib.Path(directory).rglob("*") if p.suffix in (".nbi", ".nbc"))


def test_read_only_package_caches_its_kernels_per_user(installed, tmp_path):
    home, cache = tmp_path / "home", tmp_path / "cache"
    home.mkdir()
    env = {"PYTHONPATH": str(installed), "HOME": str(home), "XDG_CACHE_HOME": str(cache)}
    done = run_read_only([installed], env, tmp_path)
    assert done.returncode == 0, done.stderr
    path, value = done.stdout.split()
    assert path.startswith(str(installed)), path  # the installed copy ran, not the source tree
    assert float(value) == round(float(jacobian(load_robot("ur5e"), np.zeros(6))[2, 1]), 6) != 0.0
    assert cache_files(cache / "numba"), "no kernel was cached in the per-user directory"
    assert not cache_files(installed), "the read-only package directory was written"
    again = run_read_only([installed], env, tmp_path)
    assert again.returncode == 0 and again.stdout == done.stdout, again.stderr


def test_nothing_writable_still_imports_and_computes(installed, tmp_path):
    home = tmp_path / "home"
    (home / ".cache").mkdir(parents=True)
    env = {"PYTHONPATH": str(installed), "HOME": str(home)}
    done = run_read_only([installed, home], env, tmp_path)
    assert done.returncode == 0, done.stderr
    path, value = done.stdout.split()
    assert path.startswith(str(installed)) and float(value) == round(float(jacobian(load_robot("ur5e"), np.zeros(6))[2, 1]), 6)
    assert not cache_files(home) and not cache_files(installed)
