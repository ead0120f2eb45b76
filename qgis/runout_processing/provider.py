"""The "runout" Processing provider: its algorithms (site, run, map, flow, predict)."""

from qgis.core import QgsProcessingProvider

from .algorithms import ALGORITHMS


class RunoutProvider(QgsProcessingProvider):
    """The provider "runout" of the Processing toolbox."""

    def id(self):
        return "runout"

    def name(self):
        return "runout"

    def longName(self):  # noqa: N802
        return "runout: rock-avalanche runout"

    def loadAlgorithms(self):  # noqa: N802
        for cls in ALGORITHMS:
            self.addAlgorithm(cls())
