from glob import glob

from setuptools import find_packages, setup

package_name = 'pma_sim'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    # the measured force map; the node's parameter schema (pma_description.param_schema)
    package_data={package_name: ['data/*.yaml', '*_parameters.yaml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='PMA shoulder maintainers',
    maintainer_email='maintainers@pma-shoulder.invalid',
    description=('MuJoCo simulator of the PMA shoulder rig, interchangeable with the hardware '
                 'bridge.'),
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'mujoco_sim = pma_sim.sim_node:main',
            'pma-plant-sample = pma_sim.family:main',
        ],
    },
)
