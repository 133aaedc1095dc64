from glob import glob

from setuptools import find_packages, setup

package_name = 'pma_control'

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
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='PMA shoulder maintainers',
    maintainer_email='maintainers@pma-shoulder.invalid',
    description='Computed torque and fuzzy torque control with muscle force allocation.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'controller = pma_control.controller_node:main',
            'pma-fuzzy-surface = pma_control.surface:main',
        ],
    },
)
