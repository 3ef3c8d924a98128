"""Data only: installed as ``aftc_jsb._data`` (scenarios, campaign specs, model bundles).

Read it through ``aftc_jsb.resources``; ``setup.py`` and ``pyproject.toml`` map this folder.
"""
