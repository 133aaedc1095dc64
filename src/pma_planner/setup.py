from glob import glob

from setuptools import find_packages, setup

package_name = 'pma_planner'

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
    description=('Genetic-algorithm and damped-least-squares joint trajectory planning with '
                 'curve fitting.'),
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'planner = pma_planner.planner_node:main',
            'pma-plan = pma_planner.cli:main',
        ],
    },
)
