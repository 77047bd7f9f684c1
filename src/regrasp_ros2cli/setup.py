from setuptools import find_packages, setup

package_name = 'regrasp_ros2cli'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='regrasp developers',
    maintainer_email='regrasp@example.org',
    description="The project's stand-in for ros2cli where it is not installed: run, service, topic, param, "
                "interface and bag.",
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            # Installed to <prefix>/bin (setup.cfg), which the workspace's setup puts on PATH.
            'ros2 = regrasp_ros2cli.cli:main',
        ],
    },
)
