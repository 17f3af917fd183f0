"""ament_python package definition; also installs with plain pip (see scripts/setup.sh)."""
from glob import glob

from setuptools import find_packages, setup

package_name = 'spacecraft_nodes'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['tests', 'tests.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/msg_schemas', glob('msg_schemas/*.yaml')),
    ],
    package_data={package_name: ['scenarios/*.yaml', 'formations/*.yaml', 'campaigns/*.yaml', 'config/*.yaml',
                                  'msg_schemas/*.yaml', 'live/static/*', 'report/*.yaml']},
    include_package_data=True,
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='spacecraft_nodes developers',
    maintainer_email='spacecraft-nodes@example.org',
    description='ROS 2 spacecraft attitude testbed with fault and cyber-attack injection.',
    license='Apache-2.0',
    python_requires='>=3.11',
    entry_points={
        'console_scripts': [
            'spacecraft = spacecraft_nodes.cli:console_main',
            'plant_node = spacecraft_nodes.graph.plant_node:main',
            'network_node = spacecraft_nodes.graph.network_node:main',
            'controller_node = spacecraft_nodes.graph.controller_node:main',
            'secure_estimator_node = spacecraft_nodes.secure_estimation.secure_estimator_node:main',
            'uio_node = spacecraft_nodes.fault_diagnosis.uio_node:main',
            'detector_node = spacecraft_nodes.graph.detector_node:main',
            'encoding_detector_node = spacecraft_nodes.graph.detector_node:main_encoding',
        ],
    },
)
