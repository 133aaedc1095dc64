"""Code style of this package, as ament_flake8 and ament_pep257 check it: pma_lint.ruff_check."""

from pma_lint.ruff_check import check


def test_lint():
    check(__file__)
