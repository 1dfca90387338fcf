from setuptools import find_packages, setup

package_name = 'velkin_core'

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
    zip_safe=True,
    maintainer='velkin developers',
    maintainer_email='velkin@example.com',
    description='Velocity kinematics of serial robot arms in Python (numpy, numba-compiled kernels), without ROS.',
    license='Apache-2.0',
)
