"""Defaults of the design parameters, in one place.

The library functions, the case-file reader and the studies take their defaults from here, so a default
is changed in one line.
"""

#: Control weight α of eq. (Jalp): the paper's Section 2.3 and Fig. 8 (a1)–(a4).
ALPHA = 0.2
#: The paper's second control weight, Fig. 8 (b1)–(b4).
ALPHA_SMALL = 0.01
#: Regularization ε_n (measurement noise on (ŷ, ŵ)) and ε_x (state penalty) of the module-controller
#: synthesis: both 1e-3; the sensitivity table of ``retrofit reproduce`` shows their effect.
EPS_N = 1e-3
EPS_X = 1e-3
#: Relative gap at which the H∞ γ iteration stops.
GAP = 1e-3
