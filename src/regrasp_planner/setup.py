from glob import glob

from setuptools import find_packages, setup

package_name = 'regrasp_planner'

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
    description='Dual-arm observation graph, view sphere, grasp candidates, next-grasp selectors and the known-shape optimum.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'planner_node = regrasp_planner.planner_node:main',
            'table1 = regrasp_planner.tools.table1:main',
        ],
    },
)
