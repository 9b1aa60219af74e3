"""setuptools' build backend with one check first: the Python that will run ancf-beam is >= 3.11.

Why: ``requires-python`` alone does not give a new user on Python 3.10 a clear answer. The pip
that Python 3.10's ``venv`` bundles (23.0) resolves the dependencies before it looks at
``Requires-Python`` and stops with "No matching distribution found for scikit-sundae" (which has
no 3.10 wheels); newer pips say "requires a different Python". pip prepares a wheel's metadata in
the target Python, so this check there prints one line whichever pip runs it. Building an sdist
is left unchecked: an sdist is not tied to the Python that builds it.
"""

import sys

from setuptools import build_meta as _setuptools

REQUIRED = (3, 11)  # scikit-sundae 1.2 (the IDA the stepper drives) requires it: pyproject's floor


def _check_python() -> None:
    """Exit with one line (no traceback) when the building Python is older than REQUIRED."""
    if sys.version_info < REQUIRED:
        raise SystemExit(f"ancf-beam requires Python >= {REQUIRED[0]}.{REQUIRED[1]}, this is "
                         f"{sys.version_info.major}.{sys.version_info.minor} ({sys.executable})")


def get_requires_for_build_wheel(config_settings=None):
    """PEP 517 hook: setuptools' ``get_requires_for_build_wheel`` after the Python check."""
    _check_python()
    return _setuptools.get_requires_for_build_wheel(config_settings)


def prepare_metadata_for_build_wheel(metadata_directory, config_settings=None):
    """PEP 517 hook: setuptools' ``prepare_metadata_for_build_wheel`` after the Python check."""
    _check_python()
    return _setuptools.prepare_metadata_for_build_wheel(metadata_directory, config_settings)


def build_wheel(wheel_directory, config_settings=None, metadata_directory=None):
    """PEP 517 hook: setuptools' ``build_wheel`` after the Python check."""
    _check_python()
    return _setuptools.build_wheel(wheel_directory, config_settings, metadata_directory)


def get_requires_for_build_editable(config_settings=None):
    """PEP 517 hook: setuptools' ``get_requires_for_build_editable`` after the Python check."""
    _check_python()
    return _setuptools.get_requires_for_build_editable(config_settings)


def prepare_metadata_for_build_editable(metadata_directory, config_settings=None):
    """PEP 517 hook: setuptools' ``prepare_metadata_for_build_editable`` after the Python check."""
    _check_python()
    return _setuptools.prepare_metadata_for_build_editable(metadata_directory, config_settings)


def build_editable(wheel_directory, config_settings=None, metadata_directory=None):
    """PEP 517 hook: setuptools' ``build_editable`` after the Python check."""
    _check_python()
    return _setuptools.build_editable(wheel_directory, config_settings, metadata_directory)


get_requires_for_build_sdist = _setuptools.get_requires_for_build_sdist
build_sdist = _setuptools.build_sdist
