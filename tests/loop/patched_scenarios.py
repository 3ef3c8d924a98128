"""A shipped scenario with some of its sections replaced or merged, for the loop tests."""

from __future__ import annotations

import tomllib

from aftc_jsb.scenario.parse import Scenario, parse_scenario, scenarios_dir


def patched_scenario(name: str, **patch) -> Scenario:
    """``name`` with each ``section=value`` merged (a table) or replaced (a value)."""
    raw = tomllib.loads((scenarios_dir() / f"{name}.toml").read_text())
    for section, values in patch.items():
        if isinstance(values, dict):
            raw[section] = {**raw.get(section, {}), **values}
        else:
            raw[section] = values
    return parse_scenario(raw, default_name=name)
