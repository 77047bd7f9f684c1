from glob import glob

from setuptools import find_packages, setup

package_name = 'regrasp_viewer'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml') + glob('config/*.rviz')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='regrasp developers',
    maintainer_email='regrasp@example.org',
    description='The robot and the object frame on TF, the RViz config and launch file, and a live 3D view in the browser.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'state_publisher_node = regrasp_viewer.state_publisher_node:main',
            'viewer_node = regrasp_viewer.viewer_node:main',
            'viewer_benchmark = regrasp_viewer.benchmarks.viewer_overhead:main',
        ],
    },
)
