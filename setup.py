from glob import glob

from setuptools import find_packages, setup

package_name = 'twolink_reach_ros'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['py.typed']},      # the API's type hints (PEP 561)
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml') + glob('config/*.json') +
         glob('config/*.xml')),
        ('share/' + package_name + '/urdf', glob('urdf/*.urdf')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='twolink_reach_ros maintainers',
    maintainer_email='maintainers@twolink-reach.invalid',
    description='Time-optimal relay control and reachable domains of a two-link arm.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'twolink_reach = twolink_reach_ros.apps.cli:main',
            'reach_server = twolink_reach_ros.ros.reach_server:main',
            'simulator = twolink_reach_ros.ros.simulator:main',
            'recorder = twolink_reach_ros.ros.recorder:main',
            'replay = twolink_reach_ros.apps.replay:main',
            'demo = twolink_reach_ros.apps.demo:main',
            'visualizer = twolink_reach_ros.ros.visualizer:main',
            'bridge = twolink_reach_ros.ros.bridge:main',
        ],
    },
)
