"""The runout Processing provider as a QGIS plugin (docs/gis.md): QGIS calls :func:`classFactory`."""


def classFactory(iface):  # noqa: N802 (QGIS's name)
    """The plugin object QGIS loads.

    Parameters
    ----------
    iface : qgis.gui.QgisInterface or None
        QGIS's interface (None under qgis_process).

    Returns
    -------
    RunoutPlugin
        The plugin: it adds the provider to the Processing registry.
    """
    from .plugin import RunoutPlugin

    return RunoutPlugin(iface)
