"""Where the shipped files are: aircraft, profiles, scenarios, campaign specs, model bundles.

The repository keeps them in its top-level ``aircraft/`` and ``data/`` folders. The build
(``setup.py``, ``pyproject.toml``) maps these onto the data-only packages
``aftc_jsb._aircraft`` and ``aftc_jsb._data``: a wheel carries them inside ``aftc_jsb/``, an
editable install reads the folders in place, and both are found here through
:mod:`importlib.resources`. ``$AFTC_JSB_ROOT`` (a folder that holds ``aircraft/`` and
``data/``) overrides both.

User paths win over shipped ones: :func:`bundle_path` takes a path that exists as it is, and
only a name that is not an existing path falls back to the shipped bundle of that name.
"""

from __future__ import annotations

import importlib.resources
import os
from pathlib import Path

from aftc_jsb.errors import AftcError

ROOT_ENV = "AFTC_JSB_ROOT"
AIRCRAFT_PACKAGE = "aftc_jsb._aircraft"
DATA_PACKAGE = "aftc_jsb._data"
DEFAULT_BUNDLE = "cvf"


def _folder(package: str, name: str) -> Path:
    """The shipped folder ``name`` (``aircraft`` or ``data``) as a directory on disk."""
    env = os.environ.get(ROOT_ENV)
    if env:
        path = Path(env) / name
        if not path.is_dir():
            raise AftcError(f"{ROOT_ENV}={env} has no {name}/ folder")
        return path
    try:
        found = importlib.resources.files(package)
    except ModuleNotFoundError:  # a checkout on sys.path that was never (re)installed
        found = Path(__file__).resolve().parent.parent / name
    if not isinstance(found, Path) or not found.is_dir():
        raise AftcError(
            f"the shipped {name}/ folder was not found ({found}): reinstall aftc-jsb "
            f"('pip install .' or 'pip install -e .') or set {ROOT_ENV}"
        )
    return found


def aircraft_dir() -> Path:
    """Our own JSBSim aircraft (JSBSim's aircraft path), with ``profiles/`` inside."""
    return _folder(AIRCRAFT_PACKAGE, "aircraft")


def profiles_dir() -> Path:
    """The aircraft profiles (TOML): ours and the stock aircraft's."""
    return aircraft_dir() / "profiles"


def data_dir() -> Path:
    """The shipped data: ``scenarios/``, ``campaigns/`` and the model bundles."""
    return _folder(DATA_PACKAGE, "data")


def scenarios_dir() -> Path:
    """The shipped scenarios (TOML)."""
    return data_dir() / "scenarios"


def campaigns_dir() -> Path:
    """The shipped campaign specs (TOML)."""
    return data_dir() / "campaigns"


def bundle_dir(name: str = DEFAULT_BUNDLE) -> Path:
    """A shipped model bundle (``cvf``: trim point, linear models, streams, learned K_t)."""
    return data_dir() / name


def bundle_path(path_or_name: str | Path) -> Path:
    """A model bundle folder: an absolute or existing path as given, else a shipped bundle.

    A name that is not an existing path (``cvf``), or one written as in the repository
    (``data/cvf``), falls back to the shipped bundle; when there is none either, the path
    is returned as given, so that the error names what the user wrote.
    """
    p = Path(path_or_name).expanduser()
    if p.is_absolute() or p.exists():
        return p
    parts = p.parts
    relative = Path(*parts[1:]) if len(parts) > 1 and parts[0] == "data" else p
    shipped = data_dir() / relative
    return shipped if shipped.exists() else p
