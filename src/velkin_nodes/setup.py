from setuptools import find_packages, setup

package_name = 'velkin_nodes'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['velkin_core', 'velkin_msgs_adapters'],
    zip_safe=True,
    maintainer='velkin developers',
    maintainer_email='velkin@example.com',
    description="ROS 2 nodes for velocity kinematics, a MuJoCo-simulated arm behind ros2_control's topics, and the velkin command line.",
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'velkin = velkin_nodes.cli:main',
            'jacobian_server = velkin_nodes.jacobian_server:main',
            'twist_resolver = velkin_nodes.twist_resolver:main',
            'wrench_to_torque = velkin_nodes.wrench_to_torque:main',
            'trajectory_generator = velkin_nodes.trajectory_generator:main',
            'bag_recorder = velkin_nodes.bag_recorder:main',
            'sim_arm = velkin_nodes.sim_arm:main',
        ],
    },
)
