from glob import glob

from setuptools import find_packages, setup

package_name = 'pma_bringup'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    # the node's parameter schema (pma_description.param_schema)
    package_data={package_name: ['*_parameters.yaml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='PMA shoulder maintainers',
    maintainer_email='maintainers@pma-shoulder.invalid',
    description='Launch files, recorder, and the paper experiments end to end.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'recorder = pma_bringup.recorder_node:main',
            'pma-launch = pma_bringup.launch_runner:main',
            'pma-bag-repair = pma_bringup.bag_repair:main',
            'pma-experiment = pma_bringup.experiment:main',
            'pma-calibrate = pma_bringup.calibrate:main',
            'pma-sweep = pma_bringup.sweep:main',
        ],
    },
)
