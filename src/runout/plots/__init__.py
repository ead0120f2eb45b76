"""Every figure of the package (Matplotlib, written as PNG; nothing is shown on screen).

:mod:`.run` the figures of one or more runs; :mod:`.ensemble` those of an ensemble;
:mod:`.reproduce` the paper's figures (Figs. 2-15).
"""

from .ensemble import plot_ensemble
from .run import COLORS, plot_energies, plot_map, plot_motion, plot_profile, plot_site, plot_thickness

__all__ = ["plot_ensemble", "plot_energies", "plot_map", "plot_motion", "plot_profile", "plot_site", "plot_thickness", "COLORS"]
