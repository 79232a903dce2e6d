"""The super-twisting controller of super_twisting.py as a plain Python prototype
(docs/extending.md): the same law without numba, flown on the reference backend
(``rotorsmc simulate scenario.toml --backend reference``). Once it works, decorating the law
with ``numba.njit`` is all the compiled backend needs (super_twisting.py)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from super_twisting import SuperTwisting


def prototype_law(t, error, state, params, subsystem, state_rate, diagnostics):
    """The super-twisting law (super_twisting.py's docstring), one subsystem."""
    lam, k1, k2, b = params
    s = error[1] + lam * error[0]
    sign_s = math.copysign(1.0, s) if s != 0.0 else 0.0
    state_rate[0] = -k2 * sign_s
    diagnostics[0] = s
    return (-lam * error[1] - k1 * math.sqrt(abs(s)) * sign_s + state[0]) / b


@dataclass(frozen=True)
class SuperTwistingPrototype(SuperTwisting):
    """SuperTwisting with the plain Python law (reference backend only)."""

    law = prototype_law
