"""aftc-jsb: the paper's adaptive fault-tolerant law on JSBSim 6-DOF aircraft.

Data flows one way: aircraft -> trim -> excitation/streams -> linearize/identify
-> learning -> scenario -> runner (6-DOF and linear reference) -> metrics/figures.
"""

__version__ = "0.1.0"
