import os
import shutil
import subprocess
import sys
from importlib.util import find_spec
from pathlib import Path

from setuptools import find_packages, setup
from setuptools.command.build_py import build_py

package_name = 'velkin_core'


class build_py_with_kernels(build_py):
    """build_py, and the built package carries a warm kernel cache (no compile on the first start of an installed node).

    numba stamps its cache by the source file's content, not its path or mtime, so the cache that ``make setup``
    compiled beside the sources (``__pycache__/*.nbi``, ``*.nbc``) is valid in the built copy: it is copied there,
    then ``velkin_core.warmup`` runs against the built copy and compiles whatever the source tree lacked. install
    copies the cache with the package (``colcon build``, ``pip install``). Where numba cannot be imported at build
    time (an isolated pip build), the kernels compile on first use instead, and the node says so in its log.
    An editable install uses the source tree's own cache and skips all of this.
    """

    def run(self):
        super().run()
        if getattr(self, 'editable_mode', False):
            return
        built = Path(self.build_lib)
        sources = Path(__file__).resolve().parent
        for source in (sources / package_name).rglob('__pycache__'):
            target = built / source.relative_to(sources)
            target.mkdir(parents=True, exist_ok=True)
            for cached in [*source.glob('*.nbi'), *source.glob('*.nbc')]:
                shutil.copy2(cached, target / cached.name)
        if find_spec('numba') is None or find_spec('numpy') is None:
            print('velkin_core: numba is not importable at build time; the kernels compile on first use', file=sys.stderr)
            return
        env = {k: v for k, v in os.environ.items() if k != 'NUMBA_CACHE_DIR'}
        env.update(PYTHONPATH=os.pathsep.join([str(built.resolve()), env.get('PYTHONPATH', '')]), PYTHONDONTWRITEBYTECODE='1')
        subprocess.run([sys.executable, '-m', 'velkin_core.warmup'], env=env, check=True)


setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['robots/*.urdf', 'robots/*.yaml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['numpy', 'numba', 'PyYAML'],
    # Optional: profile jerk_limited (velkin_core.jerk_limited) imports ruckig when it plans; without it, a VelkinError.
    extras_require={'jerk_limited': ['ruckig']},
    cmdclass={'build_py': build_py_with_kernels},
    zip_safe=True,
    maintainer='velkin developers',
    maintainer_email='velkin@example.com',
    description='Velocity kinematics of serial robot arms in Python (numpy, numba-compiled kernels), without ROS.',
    license='Apache-2.0',
)
