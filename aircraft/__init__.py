"""Data only: installed as ``aftc_jsb._aircraft`` (JSBSim aircraft, engines, profiles).

Read it through ``aftc_jsb.resources``; ``setup.py`` and ``pyproject.toml`` map this folder.
"""
