from glob import glob

from setuptools import find_packages, setup

package_name = 'regrasp_executive'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='regrasp developers',
    maintainer_email='regrasp@example.org',
    description='The modeling loop of Algorithm 1: start/cancel services, status, results and recording.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'executive_node = regrasp_executive.executive_node:main',
            'start_modeling = regrasp_executive.tools.start_modeling:main',
            'modeling_benchmark = regrasp_executive.benchmarks.modeling_benchmark:main',
            'replay_benchmark = regrasp_executive.benchmarks.replay_benchmark:main',
            'perception_benchmark = regrasp_executive.benchmarks.perception_benchmark:main',
            'hold_benchmark = regrasp_executive.benchmarks.hold_benchmark:main',
            'in_process = regrasp_executive.tools.in_process:main',
            'write_parameters = regrasp_executive.tools.write_parameters:main',
            'make_report = regrasp_executive.tools.make_report:main',
        ],
    },
)
