"""Excite and log, identify: streams, episodes, the integrators, the fits."""

# Default episode length, measured (benchmarks/bench_identify_episodes.py, 120 s total, three
# seeds, fit through JSBSim's integrators): on cvf 10 s episodes (150 ft of descent each) leave
# the phugoid 1.0-1.3 % off and the path mode with the wrong sign; 20 s (300 ft) give 0.2-0.5 %
# and the Jacobian's sign, 30 s 0.1-0.2 %; F4N and A4 at 1000 ft meet their targets with any.
DEFAULT_EPISODE_S = 20.0
