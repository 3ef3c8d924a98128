"""The package list (everything else is in pyproject.toml).

The code packages are found as usual; the repository's ``aircraft/`` and ``data/`` folders
join them as the data-only packages ``aftc_jsb._aircraft`` and ``aftc_jsb._data`` (mapped in
pyproject.toml's ``package-dir``), so that the wheel carries them (``aftc_jsb/resources.py``).
"""

from setuptools import find_packages, setup

SHIPPED = ["aftc_jsb._aircraft", "aftc_jsb._data"]

setup(packages=find_packages(include=["aftc_jsb*"]) + SHIPPED)
