"""Code style of this package, as ament_flake8 and ament_pep257 check it: pma_lint.ruff_check."""

from pma_lint.ruff_check import check


def test_lint():
    check(__file__)


def test_lint_tools():
    """tools/ belongs to no package: this one, the workspace's launcher, checks it."""
    check(__file__, '../../tools')
