"""Render a QGIS project headless to a PNG, with its legend (run by the system python3 that runs QGIS).

``python3 render_project.py PROJECT.qgz OUT.png`` prints one JSON line: the layers and whether each
is valid, the legend labels of each layer, and the share of the picture's pixels that are not
the background. tests/test_qgis.py runs it (QT_QPA_PLATFORM=offscreen).
"""

import json
import sys

from qgis.core import (QgsApplication, QgsLayerTreeLayer, QgsLayoutExporter, QgsLayoutItemLegend, QgsLayoutItemMap, QgsLayoutPoint,
                       QgsLayoutSize, QgsPrintLayout, QgsProject, QgsUnitTypes)
from qgis.PyQt.QtGui import QImage


def legend_labels(layer):
    node = QgsLayerTreeLayer(layer)
    return [str(n.data(0)) for n in layer.legend().createLayerTreeModelLegendNodes(node)]


def main(project_file, png):
    app = QgsApplication([], False)
    app.initQgis()
    project = QgsProject.instance()
    ok = project.read(project_file)
    layers = list(project.mapLayers().values())
    info = {"read": ok, "layers": {lyr.name(): lyr.isValid() for lyr in layers}, "legend": {lyr.name(): legend_labels(lyr) for lyr in layers}}
    layout = QgsPrintLayout(project)
    layout.initializeDefaults()
    page = layout.pageCollection().page(0)
    page.setPageSize(QgsLayoutSize(297, 210, QgsUnitTypes.LayoutMillimeters))
    m = QgsLayoutItemMap(layout)
    m.attemptMove(QgsLayoutPoint(5, 5, QgsUnitTypes.LayoutMillimeters))
    m.attemptResize(QgsLayoutSize(200, 200, QgsUnitTypes.LayoutMillimeters))
    visible = [lyr for lyr in project.layerTreeRoot().checkedLayers()]
    m.setLayers(visible)
    m.setExtent(visible[-1].extent())  # the bottom layer: the hillshade of the DEM
    layout.addLayoutItem(m)
    legend = QgsLayoutItemLegend(layout)
    legend.setTitle("runout")
    legend.setLinkedMap(m)
    legend.attemptMove(QgsLayoutPoint(210, 5, QgsUnitTypes.LayoutMillimeters))
    layout.addLayoutItem(legend)
    settings = QgsLayoutExporter.ImageExportSettings()
    settings.dpi = 60
    res = QgsLayoutExporter(layout).exportToImage(png, settings)
    img = QImage(png)
    bg = img.pixel(0, 0)
    step = 4
    total = busy = 0
    for y in range(0, img.height(), step):
        for x in range(0, img.width(), step):
            total += 1
            busy += img.pixel(x, y) != bg
    info.update(export=int(res), width=img.width(), height=img.height(), not_background=busy / max(total, 1),
                legend_in_layout=[str(legend.model().data(legend.model().index(k, 0), 0)) for k in range(legend.model().rowCount())])
    print(json.dumps(info))
    app.exitQgis()


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
