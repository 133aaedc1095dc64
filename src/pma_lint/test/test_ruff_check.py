"""
pma_lint.ruff_check fails a package with a violation and passes a clean one.

Each case is a package made in a temporary directory (src/<pkg>/<pkg>/ and test/), checked with
the rules pma_lint installs; the last tests tie those rules to the workspace's root ruff.toml.
"""

from pathlib import Path
import tomllib

from pma_lint.ruff_check import check, CONFIG, HEADER, main_with_errors
import pytest

#: pma_lint's source directory and the workspace root (src/pma_lint/test/this file)
SOURCE = Path(__file__).resolve().parents[1]
ROOT = SOURCE.parents[1]

CLEAN = '''\
"""A module as ament_flake8 and ament_pep257 want it."""

import os


def home():
    """Return the home directory."""
    return os.environ.get('HOME', '')
'''
#: a bad module for a rule of each ament linter: {ament's code: (ruff's name, module)}
BAD = {
    'F401': ('unused-import', 'import os\n'),                       # pyflakes
    'Q000': ('bad-quotes-inline-string', 'NAME = "pma"\n'),         # flake8-quotes: '...'
    'E501': ('line-too-long', f"NAME = '{'x' * 91}'\n"),            # max-line-length = 99
    'D213': ('multiline-docstring-summary-on-first-line',          # pydocstyle (D212 ignored)
             'def f():\n    """Summary.\n\n    More.\n    """\n'),
    'I001': ('unsorted-imports', 'import sys\nimport os\n\nprint(os, sys)\n'),  # google order
}


def _package(tmp_path, module):
    """Make a package `demo` with one module and a test/ directory; return its test file."""
    pkg = tmp_path / 'src' / 'demo'
    (pkg / 'demo').mkdir(parents=True)
    (pkg / 'test').mkdir()
    (pkg / 'demo' / '__init__.py').write_text('"""Demo package."""\n')
    (pkg / 'demo' / 'mod.py').write_text(module)
    test_file = pkg / 'test' / 'test_lint.py'
    test_file.write_text('from pma_lint.ruff_check import check\n\n\n'
                         'def test_lint():\n    check(__file__)\n')
    return test_file


def test_the_rules_are_installed_with_the_module():
    assert CONFIG.is_file(), f'no {CONFIG}: is it package_data in setup.py?'


def test_a_clean_package_passes(tmp_path):
    test_file = _package(tmp_path, CLEAN)
    rc, report = main_with_errors(test_file.parents[1])
    assert rc == 0, report
    check(test_file)


def test_a_line_of_99_characters_passes(tmp_path):
    test_file = _package(tmp_path, f"NAME = '{'x' * 90}'\n")
    assert len(test_file.parents[1].joinpath('demo', 'mod.py').read_text().rstrip('\n')) == 99
    check(test_file)


@pytest.mark.parametrize('code', sorted(BAD))
def test_a_violation_fails(tmp_path, code):
    name, module = BAD[code]
    test_file = _package(tmp_path, module)
    rc, report = main_with_errors(test_file.parents[1], cwd=test_file.parents[2])
    assert rc == 1, report
    assert report.startswith('demo/demo/mod.py:') and f': {name}: ' in report, report
    with pytest.raises(AssertionError) as failure:
        check(test_file)
    message = str(failure.value)
    assert message.startswith(HEADER) and f': {name}: ' in message, message
    assert f'ruff check --config {CONFIG}' in message, message


def test_check_takes_paths_relative_to_the_package(tmp_path):
    test_file = _package(tmp_path, CLEAN)
    tools = tmp_path / 'tools'
    tools.mkdir()
    (tools / 'bad.py').write_text(BAD['F401'][1])
    check(test_file, 'demo')
    with pytest.raises(AssertionError, match=BAD['F401'][0]):
        check(test_file, '../../tools')


def test_nothing_to_check_fails(tmp_path):
    rc, report = main_with_errors(tmp_path)
    assert rc != 0 and 'No Python files found' in report, report


def test_a_missing_configuration_fails(tmp_path):
    test_file = _package(tmp_path, CLEAN)
    rc, report = main_with_errors(test_file.parents[1], config=tmp_path / 'ruff.toml')
    assert rc == 1 and 'no ruff configuration' in report, report


def test_the_root_ruff_toml_extends_these_rules():
    """One copy of the rules: the workspace's ruff.toml extends pma_lint's, and nothing else."""
    root = tomllib.loads((ROOT / 'ruff.toml').read_text())
    assert list(root) == ['extend'], root
    assert (ROOT / root['extend']).resolve() == SOURCE / 'pma_lint' / 'ruff_rules.toml'
    # the installed copy is the source's (an install older than the rules would test old ones)
    assert CONFIG.read_text() == (SOURCE / 'pma_lint' / 'ruff_rules.toml').read_text(), \
        f'{CONFIG} differs from the source: rebuild pma_lint'


@pytest.mark.parametrize('code', sorted(BAD))
def test_the_root_ruff_toml_reports_the_same(tmp_path, code):
    """`ruff check --config ruff.toml src/<package>` from the root says what the test says."""
    test_file = _package(tmp_path, BAD[code][1])
    ours = main_with_errors(test_file.parents[1], cwd=tmp_path)
    readme = main_with_errors(test_file.parents[1], config=ROOT / 'ruff.toml', cwd=tmp_path)
    assert ours == readme and ours[0] == 1, (ours, readme)
