"""The plugin: adds the "runout" provider to the Processing registry (also under qgis_process)."""

from qgis.core import QgsApplication

from .provider import RunoutProvider


class RunoutPlugin:
    """Registers :class:`RunoutProvider` with QGIS's Processing registry."""

    def __init__(self, iface):
        self.iface = iface
        self.provider = None

    def initProcessing(self):  # noqa: N802 (QGIS's name): called by qgis_process and by the desktop
        if self.provider is None:
            self.provider = RunoutProvider()
            QgsApplication.processingRegistry().addProvider(self.provider)

    def initGui(self):  # noqa: N802
        self.initProcessing()

    def unload(self):
        if self.provider is not None:
            QgsApplication.processingRegistry().removeProvider(self.provider)
            self.provider = None
