from setuptools import find_packages, setup

package_name = 'pma_lint'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    # the rules, installed next to the module that runs them
    package_data={package_name: ['ruff_rules.toml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='PMA shoulder maintainers',
    maintainer_email='maintainers@pma-shoulder.invalid',
    description=("The workspace's code style test, as ament_flake8 and ament_pep257 check a ROS 2 "
                 'package: ruff with the rules of pma_lint/ruff_rules.toml, called from each '
                 "package's test/test_lint.py."),
    license='Apache-2.0',
    tests_require=['pytest'],
)
