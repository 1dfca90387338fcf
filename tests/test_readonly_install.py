"""velkin_core installed by pip (not editable) carries its kernel cache, and in a read-only directory (system
site-packages) still imports and runs.

The build copies the cache compiled beside the sources into the package (numba stamps it by the source's content),
so a writable install loads it and compiles nothing. A read-only package directory cannot hold numba's index for new
kernels: the cache then goes to the per-user cache directory; when no directory at all can be written, the kernels
compile in memory. The read-only directories are read-only bind mounts in a private mount namespace
(``unshare -m``), so that even root cannot write them.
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


def snapshot(directory):
    """Every file below directory with its size and modification time: what a write would change."""
    return {p: (p.stat().st_size, p.stat().st_mtime_ns) for p in pathlib.Path(directory).rglob("*") if p.is_file()}


def test_read_only_package_caches_its_kernels_per_user(installed, tmp_path):
    home, cache = tmp_path / "home", tmp_path / "cache"
    home.mkdir()
    env = {"PYTHONPATH": str(installed), "HOME": str(home), "XDG_CACHE_HOME": str(cache)}
    before = snapshot(installed)
    done = run_read_only([installed], env, tmp_path)
    assert done.returncode == 0, done.stderr
    path, value = done.stdout.split()
    assert path.startswith(str(installed)), path  # the installed copy ran, not the source tree
    assert float(value) == round(float(jacobian(load_robot("ur5e"), np.zeros(6))[2, 1]), 6) != 0.0
    assert cache_files(cache / "numba"), "no kernel was cached in the per-user directory"
    assert snapshot(installed) == before, "the read-only package directory was written"
    again = run_read_only([installed], env, tmp_path)
    assert again.returncode == 0 and again.stdout == done.stdout, again.stderr


def test_nothing_writable_still_imports_and_computes(installed, tmp_path):
    home = tmp_path / "home"
    (home / ".cache").mkdir(parents=True)
    env = {"PYTHONPATH": str(installed), "HOME": str(home)}
    before = snapshot(installed)
    done = run_read_only([installed, home], env, tmp_path)
    assert done.returncode == 0, done.stderr
    path, value = done.stdout.split()
    assert path.startswith(str(installed)) and float(value) == round(float(jacobian(load_robot("ur5e"), np.zeros(6))[2, 1]), 6)
    assert not cache_files(home) and snapshot(installed) == before


def test_pip_installed_package_loads_the_kernels_it_carries(installed, tmp_path):
    """A plain pip install leaves a warm cache: the installed copy's first run compiles no kernel."""
    script = ("import velkin_core, velkin_core.jit as jit; from velkin_core.warmup import warm_up; warm_up();"
              "print(velkin_core.__file__); print(jit.compilations())")
    env = {"PYTHONPATH": str(installed), "HOME": str(tmp_path), "PATH": os.environ["PATH"]}
    done = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, cwd=tmp_path, timeout=600)
    assert done.returncode == 0, done.stderr
    path, compiled = done.stdout.split()
    assert path.startswith(str(installed)), path
    assert compiled == "0", f"the installed package compiled {compiled} kernels on its first run"
