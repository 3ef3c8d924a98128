"""Scenarios: faults (eq. 17), disturbances (G(x), F w(t), wind) and law settings, from TOML."""

from aftc_jsb.scenario.parse import Scenario, load_scenario, parse_scenario, shipped_scenarios

__all__ = ["Scenario", "load_scenario", "parse_scenario", "shipped_scenarios"]
