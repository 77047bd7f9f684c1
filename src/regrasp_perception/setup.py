from glob import glob

from setuptools import find_packages, setup

package_name = 'regrasp_perception'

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
    description='Object-frame colored model from head-camera views: self-filter, voxel map, color ICP, update ratio, evaluation.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'perception_node = regrasp_perception.perception_node:main',
            'rebuild_model = regrasp_perception.tools.rebuild_model:main',
        ],
    },
)
