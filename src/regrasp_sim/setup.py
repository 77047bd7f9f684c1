from glob import glob

from setuptools import find_packages, setup

package_name = 'regrasp_sim'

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
    description='MuJoCo simulation of the TALOS humanoid holding an object in front of its head RGB-D camera.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'sim_node = regrasp_sim.sim_node:main',
            'render_views = regrasp_sim.tools.render_views:main',
            'sim_benchmark = regrasp_sim.benchmarks.sim_benchmark:main',
        ],
    },
)
