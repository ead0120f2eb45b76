"""The bins of the histograms that a hazard map keeps for every cell, and what each map writes of them.

Each bin is about 15 % wide, so that the percentiles interpolated within a bin
(:func:`runout.maps.outputs.percentile_of_histogram`) are good to a few per cent; the first
bin holds 0, the last everything above its lower edge.  A :class:`Quantity` declares one
histogram: its key in the chunk files (``hist_KEY``), its rasters' stem, its bins, its unit
and the percentiles written of it (``STEM_pQ.tif``).
"""

from dataclasses import dataclass

import numpy as np

SPEED_EDGES = np.concatenate([[0.0], np.geomspace(0.25, 250.0, 48)])  # the speed in a cell [m/s]
ARRIVAL_EDGES = np.concatenate([[0.0], np.geomspace(0.5, 7200.0, 48)])  # the time the mass first reaches a cell [s]
PRESSURE_EDGES = np.concatenate([[0.0], np.geomspace(1e2, 1e8, 96)])  # the impact pressure rho_b v^2 in a cell [Pa] (bins of 15.7 %)


@dataclass(frozen=True)
class Quantity:
    """One per-cell histogram of a map and the percentile rasters written of it.

    Parameters
    ----------
    key : str
        Its name in a chunk file (``hist_KEY``) and in :attr:`runout.maps.MapRun.QUANTITIES`.
    stem : str
        The rasters' stem: ``STEM_pQ.tif`` for each percentile ``Q``.
    edges : numpy.ndarray
        The bins' edges, ascending [the unit].
    unit : str
        The values' unit (the rasters' ``units`` tag).
    percentiles : tuple of int
        The percentiles written [%].
    """

    key: str
    stem: str
    edges: np.ndarray
    unit: str
    percentiles: tuple

    @property
    def bins(self) -> int:
        """The number of bins [-]."""
        return self.edges.size - 1


SPEED = Quantity("v", "speed", SPEED_EDGES, "m/s", (50, 90))
ARRIVAL = Quantity("t", "arrival", ARRIVAL_EDGES, "s", (50,))
PRESSURE = Quantity("p", "pressure", PRESSURE_EDGES, "Pa", SPEED.percentiles)  # the percentiles of the speed's: rho_b v^2 of the same members
