"""Every unit conversion constant of the package, each from its exact definition.

JSBSim works in feet, knots, pounds and radians; the paper's coordinates are in metres, m/s
and degrees (:mod:`aftc_jsb.plant.coords`). Any conversion between the two uses these names:
no other module writes a conversion factor as a number (``tests/test_units.py`` checks that).

Definitions (all exact):

* international foot: 0.3048 m (International Yard and Pound Agreement, 1959); the inch is
  1/12 ft = 0.0254 m.
* international nautical mile: 1852 m (International Hydrographic Conference, 1929; BIPM SI
  Brochure, 9th ed., Table 8); the knot is 1 nmi/h = 1852/3600 m/s.
* standard acceleration of gravity g0: 9.80665 m/s^2 (3rd CGPM, 1901).
* international avoirdupois pound (mass): 0.45359237 kg (1959 agreement); the pound-force is
  the weight of that mass at g0, 0.45359237 * 9.80665 N = 4.4482216152605 N; the slug is the
  mass that 1 lbf accelerates at 1 ft/s^2, lbf / (ft/s^2) = 14.5939029372... kg.
* the degree: pi/180 rad (SI Brochure, Table 8).

In float, each derived constant is the expression written below, evaluated left to right
with IEEE double rounding (so ``KT_TO_FPS`` is 1852/3600 rounded, then divided by 0.3048 and
rounded again). These are bit for bit the values the package used before this module held
them: ``FT_TO_M`` 0.3048, ``1.0 / 0.3048``, ``180.0 / math.pi``, ``math.pi / 180.0``,
``KT_TO_FPS`` written 1.6878098571011957 and ``NM_TO_FT`` 6076.115485564304 (the same
doubles), so every shipped output is unchanged. No constant is a shortened decimal: the knot
in ft/s is not 1.68781, the knot in m/s not 0.514444 and the metre in ft not 3.28084.

Atmosphere model constants (the ISA lapse rate and exponent in
:func:`aftc_jsb.carrier.ship.isa_density_ratio`) and model coefficients (the rounded 9.81 of
the textbook plant in :mod:`aftc_jsb.learning.synthetic`) are not unit conversions and stay
with their models. One conversion keeps its own float order for its bits:
:func:`aftc_jsb.sysid.structured.kinematic_rows` multiplies by ``math.pi`` and then divides
by 180 (a different rounding from ``* DEG_TO_RAD``), as the shipped bundles were identified.
"""

from __future__ import annotations

import math
from typing import Final

# -- length ------------------------------------------------------------------------------------
FT_TO_M: Final = 0.3048  # international foot, exact
FT_PER_M: Final = 1.0 / FT_TO_M  # 3.280839895013123...: 1 / 0.3048, correctly rounded
IN_TO_M: Final = 0.0254  # international inch, exact (1/12 ft)
IN_PER_FT: Final = 12.0
IN_PER_M: Final = 1.0 / IN_TO_M  # 39.37007874015748
NM_TO_M: Final = 1852.0  # international nautical mile, exact
NM_TO_FT: Final = NM_TO_M / FT_TO_M  # 6076.115485564304

# -- speed -------------------------------------------------------------------------------------
S_PER_HOUR: Final = 3600.0
KT_TO_MPS: Final = NM_TO_M / S_PER_HOUR  # 1852/3600 = 0.51444...: the knot, exact as a ratio
KT_TO_FPS: Final = KT_TO_MPS / FT_TO_M  # 1.6878098571011957 ft/s per knot

# -- angle -------------------------------------------------------------------------------------
DEG_TO_RAD: Final = math.pi / 180.0  # 0.017453292519943295
RAD_TO_DEG: Final = 180.0 / math.pi  # 57.29577951308232

# -- gravity, mass and force -------------------------------------------------------------------
G0_MPS2: Final = 9.80665  # standard acceleration of gravity, exact
G0_FPS2: Final = G0_MPS2 / FT_TO_M  # 32.17404855643044 ft/s^2
LB_TO_KG: Final = 0.45359237  # international avoirdupois pound, exact
LBF_TO_N: Final = LB_TO_KG * G0_MPS2  # 4.4482216152605 N
SLUG_TO_KG: Final = LBF_TO_N / FT_TO_M  # 14.593902937206362 kg: 1 lbf s^2 / ft
