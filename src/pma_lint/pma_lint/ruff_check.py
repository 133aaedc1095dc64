"""
Run ruff with the workspace's rules on a package, as ament_flake8's `main_with_errors` does flake8.

Each package's test/test_lint.py is

    from pma_lint.ruff_check import check


    def test_lint():
        check(__file__)

with `<test_depend>pma_lint</test_depend>` in its package.xml. The rules are `ruff_rules.toml`
next to this module, installed with it (package data), so an installed pma_lint needs no source
tree; the workspace's root ruff.toml extends the same file. To see and fix what the test reports,
from the workspace root: `ruff check --config ruff.toml src/<package>` (`--fix` for the automatic
fixes). With the installed rules on any path: `python3 -m pma_lint.ruff_check PATH...`.
"""

from pathlib import Path
import subprocess
import sys

#: The rules (ament_flake8 + ament_pep257 as ruff selections), shipped with this module
CONFIG = Path(__file__).resolve().with_name('ruff_rules.toml')
#: How a failing check() starts its message
HEADER = 'code style violations (ament_flake8 / ament_pep257 rules):'


def main_with_errors(*paths, config=CONFIG, cwd=None, timeout=120):
    """
    Run `ruff check` with the rules of `config` on paths (files or directories).

    Return (rc, report): 0 and ruff's summary when every file passes; else non-zero and what
    ruff printed, one violation a line (`file:line:col: code message`, the file relative to
    `cwd` when under it). Paths without a Python file fail too: a check of nothing would
    pass silently.
    """
    if not paths:
        raise ValueError('main_with_errors: no path to check')
    config = Path(config)
    if not config.is_file():
        return 1, f'no ruff configuration at {config}'
    try:
        proc = subprocess.run(
            [sys.executable, '-m', 'ruff', 'check', '--no-cache', '--config', str(config),
             '--output-format', 'concise', *(str(p) for p in paths)],
            cwd=cwd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired as exc:
        return 1, f'ruff did not finish in {timeout} s: {exc}'
    report = proc.stdout + proc.stderr
    if proc.returncode == 0 and 'No Python files found' in proc.stderr:
        return 1, report
    return proc.returncode, report


def check(test_file, *paths):
    """
    Fail the calling test unless the package of test_file keeps to the workspace's rules.

    test_file is a module of the package's test/ directory (the caller's `__file__`); the
    package is that directory's parent. paths, relative to the package or absolute, are checked
    instead of the whole package. The failure (an AssertionError, as ament_flake8's tests
    assert `rc == 0`) carries ruff's report and the command that reproduces it.
    """
    __tracebackhide__ = True                     # pytest shows the caller, not this frame
    package = Path(test_file).resolve().parents[1]
    targets = [(package / p).resolve() for p in paths] or [package]
    rc, report = main_with_errors(*targets, cwd=package.parent)
    if rc != 0:
        command = ' '.join(['ruff check --config', str(CONFIG), *(str(t) for t in targets)])
        raise AssertionError(f'{HEADER}\n{report.rstrip()}\n(by hand: `{command}`, `--fix` '
                             'for the automatic fixes)')


def main(argv=None):
    """`python3 -m pma_lint.ruff_check PATH...`: print the report, return ruff's exit code."""
    paths = sys.argv[1:] if argv is None else argv
    rc, report = main_with_errors(*(paths or ['.']))
    print(report, end='')
    return rc


if __name__ == '__main__':
    sys.exit(main())
