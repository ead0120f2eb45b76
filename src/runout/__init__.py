"""runout: energy-based lumped-mass runout of rock avalanches and debris flows.

The General Model (G-M) of "Modeling of runout length of high-speed granular masses"
with its special cases, the Coulomb (C-M) and Voellmy (V-M) models.
"""

from .cases import CASES, Planes, Scenario, get_case
from .geometry import Profile, planes
from .params import SPECS, ParameterError, Params
from .rheology import REGISTRY as MODELS
from .solver import Result, simulate

__version__ = "0.1.0"
__all__ = ["simulate", "Params", "Scenario", "Planes", "Profile", "planes", "ParameterError", "SPECS", "CASES", "MODELS", "Result", "get_case", "__version__"]
