"""Outputs that open styled: QGIS styles (``.qml``) beside the GeoTIFFs, styles inside the GeoPackages
(their ``layer_styles`` table), a QGIS project (``.qgz``) beside each map, and a self-contained
HTML report (docs/gis.md).

The styles are generated from what each writer declares of its output: a raster's unit
decides its ramp (``"1"``, a fraction of members: 0 to 1; any other unit: 0 to the raster's
greatest value, the unit in every legend label), a zones layer's levels its outlines. QML and
the project are QGIS's XML formats (QGIS 3.22 reads them; tested headless in CI).
"""

from __future__ import annotations

import base64
import html
import math
import sqlite3
import uuid
import zipfile
from datetime import datetime, timezone
from pathlib import Path as FsPath
from xml.etree import ElementTree as ET

import numpy as np

QGIS_VERSION = "3.22.16"
FRACTION_UNIT = "1"  # the unit of a fraction of members (p_reach, p_deposit): a ramp over 0 to 1
# colour ramps (five stops, low to high): fractions in yellow to red, magnitudes in viridis
FRACTION_RAMP = ("#ffffb2", "#fecc5c", "#fd8d3c", "#f03b20", "#bd0026")
MAGNITUDE_RAMP = ("#440154", "#3b528b", "#21918c", "#5ec962", "#fde725")
ZONE_COLOURS = ("#2166ac", "#f4a582", "#b2182b", "#762a83", "#1b7837")  # the zones' outlines, lowest level first


def nice_ceiling(v: float) -> float:
    """The smallest of 1, 2, 5 times a power of ten that is at least ``v`` (the top of a ramp).

    Parameters
    ----------
    v : float
        A positive value [any unit].

    Returns
    -------
    float
        The ceiling [the same unit]; 1 for a value that is not positive and finite.
    """
    if not (math.isfinite(v) and v > 0):
        return 1.0
    p = 10.0 ** math.floor(math.log10(v))
    return next(m * p for m in (1.0, 2.0, 5.0, 10.0) if m * p >= v * (1 - 1e-12))


def _el(parent, tag: str, text: str | None = None, **attrs) -> ET.Element:
    e = ET.SubElement(parent, tag, {k: str(v) for k, v in attrs.items()})
    if text is not None:
        e.text = text
    return e


def raster_pipe(values: np.ndarray, units: str) -> ET.Element:
    """The ``<pipe>`` of a raster's style: a pseudocolour ramp from its unit, transparent at 0.

    Parameters
    ----------
    values : numpy.ndarray
        The raster's values (NaN: nodata) [``units``].
    units : str
        Their unit: :data:`FRACTION_UNIT` gives a ramp over 0 to 1, any other a ramp over 0 to
        :func:`nice_ceiling` of the greatest value, each legend label with the unit.

    Returns
    -------
    xml.etree.ElementTree.Element
        The element (QGIS's ``singlebandpseudocolor`` renderer).
    """
    fraction = units == FRACTION_UNIT
    finite = values[np.isfinite(values)]
    top = 1.0 if fraction else nice_ceiling(float(finite.max()) if finite.size else 0.0)
    ramp = FRACTION_RAMP if fraction else MAGNITUDE_RAMP
    pipe = ET.Element("pipe")
    prov = _el(pipe, "provider")
    _el(prov, "resampling", enabled="false", maxOversampling="2", zoomedInResamplingMethod="nearestNeighbour", zoomedOutResamplingMethod="nearestNeighbour")
    r = _el(pipe, "rasterrenderer", type="singlebandpseudocolor", band="1", opacity="1", alphaBand="-1", classificationMin="0", classificationMax=repr(top),
            nodataColor="")
    tr = _el(r, "rasterTransparency")
    lst = _el(tr, "singleValuePixelList")
    _el(lst, "pixelListEntry", min="0", max="0", percentTransparent="100")  # 0: nothing reached the cell
    mm = _el(r, "minMaxOrigin")
    for tag, text in (("limits", "None"), ("extent", "WholeRaster"), ("statAccuracy", "Estimated"), ("cumulativeCutLower", "0.02"),
                      ("cumulativeCutUpper", "0.98"), ("stdDevFactor", "2")):
        _el(mm, tag, text)
    shader = _el(_el(r, "rastershader"), "colorrampshader", colorRampType="INTERPOLATED", classificationMode="1", clip="0", minimumValue="0",
                 maximumValue=repr(top), labelPrecision="3")
    for k, colour in enumerate(ramp):
        v = top * k / (len(ramp) - 1)
        label = f"{v:g}" + ("" if fraction else f" {units}")
        _el(shader, "item", alpha="255", value=repr(v), label=label, color=colour)
    _el(shader, "rampLegendSettings", prefix="", suffix="" if fraction else f" {units}", direction="0", orientation="2", minimumLabel="",
        maximumLabel="", useContinuousLegend="0")  # the legend: one labelled entry per stop
    _el(pipe, "brightnesscontrast", brightness="0", contrast="0", gamma="1")
    _el(pipe, "huesaturation", saturation="0", grayscaleMode="0", colorizeOn="0", colorizeRed="255", colorizeGreen="128", colorizeBlue="128",
        colorizeStrength="100")
    _el(pipe, "rasterresampler", maxOversampling="2")
    return pipe


def hillshade_pipe() -> ET.Element:
    """The ``<pipe>`` of a DEM drawn as a hillshade (sun from the north-west at 45 deg, as runout's figures).

    Returns
    -------
    xml.etree.ElementTree.Element
        The element (QGIS's ``hillshade`` renderer).
    """
    pipe = ET.Element("pipe")
    r = _el(pipe, "rasterrenderer", type="hillshade", band="1", opacity="1", alphaBand="-1", zenith="45", azimuth="315", zFactor="1",
            multidirection="0", nodataColor="")
    _el(r, "rasterTransparency")
    _el(pipe, "brightnesscontrast", brightness="0", contrast="0", gamma="1")
    _el(pipe, "rasterresampler", maxOversampling="2")
    return pipe


def _qml(children) -> str:
    root = ET.Element("qgis", version=QGIS_VERSION, styleCategories="AllStyleCategories", hasScaleBasedVisibilityFlag="0")
    for c in children:
        root.append(c)
    _el(root, "blendMode", "0")
    return "<!DOCTYPE qgis PUBLIC 'http://mrcc.com/qgis.dtd' 'SYSTEM'>\n" + ET.tostring(root, encoding="unicode") + "\n"


def write_raster_style(tif, values: np.ndarray, units: str) -> FsPath:
    """The ``.qml`` beside a GeoTIFF (:func:`raster_pipe`); QGIS loads it with the raster.

    Parameters
    ----------
    tif : path
        The GeoTIFF.
    values : numpy.ndarray
        Its values (NaN: nodata) [``units``].
    units : str
        Their unit.

    Returns
    -------
    pathlib.Path
        The ``.qml`` written.
    """
    q = FsPath(tif).with_suffix(".qml")
    q.write_text(_qml([raster_pipe(values, units)]))
    return q


def _fill_symbol(parent, name: str, colour: str, width: float = 0.6) -> None:
    """An outline-only fill symbol (QGIS's SimpleFill, no brush)."""
    s = _el(parent, "symbol", type="fill", name=name, alpha="1", clip_to_extent="1", force_rhr="0")
    lay = _el(s, "layer", **{"class": "SimpleFill", "enabled": "1", "pass": "0", "locked": "0"})
    opts = _el(lay, "Option", type="Map")
    rgb = ",".join(str(int(colour[i:i + 2], 16)) for i in (1, 3, 5))
    for k, v in (("color", "0,0,0,0"), ("style", "no"), ("outline_color", f"{rgb},255"), ("outline_style", "solid"), ("outline_width", f"{width:g}"),
                 ("outline_width_unit", "MM"), ("joinstyle", "bevel")):
        _el(opts, "Option", name=k, type="QString", value=v)


def zones_renderer(levels, field: str = "p_reach_min") -> ET.Element:
    """The renderer of a zones layer: one outline per level, coloured by level.

    Parameters
    ----------
    levels : sequence of float
        The zones' levels [-] (the values of ``field``).
    field : str, optional
        The layer's field of the level.

    Returns
    -------
    xml.etree.ElementTree.Element
        A ``categorizedSymbol`` ``<renderer-v2>``.
    """
    r = ET.Element("renderer-v2", type="categorizedSymbol", attr=field, forceraster="0", symbollevels="0", enableorderby="0")
    cats, syms = _el(r, "categories"), _el(r, "symbols")
    for k, level in enumerate(levels):
        _el(cats, "category", render="true", symbol=str(k), value=repr(float(level)), label=f"{field.split('_min')[0]} >= {level:g}")
        _fill_symbol(syms, str(k), ZONE_COLOURS[k % len(ZONE_COLOURS)], 0.4 + 0.3 * k)
    return r


def lines_renderer(colour: str = "#333333", width: float = 0.26, alpha: float = 0.5) -> ET.Element:
    """The renderer of a line layer (the sample paths): one thin line.

    Parameters
    ----------
    colour : str, optional
        ``#rrggbb``.
    width : float, optional
        [mm].
    alpha : float, optional
        Opacity [-].

    Returns
    -------
    xml.etree.ElementTree.Element
        A ``singleSymbol`` ``<renderer-v2>``.
    """
    r = ET.Element("renderer-v2", type="singleSymbol", forceraster="0", symbollevels="0", enableorderby="0")
    s = _el(_el(r, "symbols"), "symbol", type="line", name="0", alpha=f"{alpha:g}", clip_to_extent="1", force_rhr="0")
    lay = _el(s, "layer", **{"class": "SimpleLine", "enabled": "1", "pass": "0", "locked": "0"})
    opts = _el(lay, "Option", type="Map")
    rgb = ",".join(str(int(colour[i:i + 2], 16)) for i in (1, 3, 5))
    for k, v in (("line_color", f"{rgb},255"), ("line_width", f"{width:g}"), ("line_width_unit", "MM"), ("line_style", "solid")):
        _el(opts, "Option", name=k, type="QString", value=v)
    return r


def store_layer_style(gpkg, layer: str, renderer: ET.Element, geometry_column: str = "geom") -> None:
    """A layer's style inside its GeoPackage: the ``layer_styles`` table QGIS reads as the default style.

    Parameters
    ----------
    gpkg : path
        The GeoPackage.
    layer : str
        The layer (table) name.
    renderer : xml.etree.ElementTree.Element
        Its ``<renderer-v2>``.
    geometry_column : str, optional
        The layer's geometry column (pyogrio's GeoPackages: ``geom``).
    """
    qml = _qml([renderer])
    with sqlite3.connect(gpkg) as db:
        db.execute("CREATE TABLE IF NOT EXISTS layer_styles (id INTEGER PRIMARY KEY AUTOINCREMENT, f_table_catalog TEXT(256), f_table_schema TEXT(256), "
                   "f_table_name TEXT(256), f_geometry_column TEXT(256), styleName TEXT(30), styleQML TEXT, styleSLD TEXT, useAsDefault BOOLEAN, "
                   "description TEXT, owner TEXT(30), ui TEXT(30), update_time DATETIME DEFAULT CURRENT_TIMESTAMP)")
        db.execute("DELETE FROM layer_styles WHERE f_table_name = ?", (layer,))
        db.execute("INSERT INTO layer_styles (f_table_catalog, f_table_schema, f_table_name, f_geometry_column, styleName, styleQML, styleSLD, "
                   "useAsDefault, description, owner) VALUES ('', '', ?, ?, ?, ?, '', 1, 'written by runout', '')",
                   (layer, geometry_column, layer, qml))
        # not registered in gpkg_contents: readers that take a file's first layer see only the data (QGIS reads the table by SQL)


def _srs(parent, crs_wkt: str | None) -> None:
    srs = _el(_el(parent, "srs"), "spatialrefsys", nativeFormat="Wkt")
    _el(srs, "wkt", crs_wkt or "")


def _maplayer(parent, layer: dict, source: str) -> None:
    """One ``<maplayer>`` of a project: its source, CRS and style."""
    ml = _el(parent, "maplayer", type=layer["type"], hasScaleBasedVisibilityFlag="0", styleCategories="AllStyleCategories", refreshOnNotifyEnabled="0",
             autoRefreshEnabled="0", autoRefreshTime="0", minScale="1e+08", maxScale="0",
             **({"geometry": layer["geometry"], "wkbType": layer["geometry"]} if layer["type"] == "vector" else {}))
    _el(ml, "id", layer["id"])
    _el(ml, "datasource", source)
    _el(ml, "layername", layer["name"])
    _srs(ml, layer["crs"])
    _el(ml, "provider", "gdal" if layer["type"] == "raster" else "ogr", encoding="UTF-8")
    ml.append(layer["style"])
    _el(ml, "blendMode", "0")


def write_project(path, title: str, layers: list[dict], crs_wkt: str | None) -> FsPath:
    """A QGIS project (``.qgz``): the layers in the given order, top first, each with its style.

    Parameters
    ----------
    path : path
        The ``.qgz`` file.
    title : str
        The project's title.
    layers : list of dict
        Top first. Each: ``name``, ``file`` (the raster or GeoPackage), ``type`` (``"raster"`` or
        ``"vector"``), ``style`` (a ``<pipe>`` or ``<renderer-v2>`` element), ``crs`` (WKT or
        None), ``visible`` (bool); a vector's ``layer`` (its table) and ``geometry``
        (``"Polygon"``, ``"Line"``).
    crs_wkt : str or None
        The project's CRS (the DEM's).

    Returns
    -------
    pathlib.Path
        The file written. Files in its folder are named relative to it (the folder can be
        moved), others absolute.
    """
    import os

    path = FsPath(path)
    root = ET.Element("qgis", projectname=title, version=QGIS_VERSION)
    _el(root, "homePath", path="")
    _el(root, "title", title)
    pc = _el(_el(root, "projectCrs"), "spatialrefsys", nativeFormat="Wkt")
    _el(pc, "wkt", crs_wkt or "")
    tree = _el(root, "layer-tree-group")
    _el(tree, "customproperties")
    maps = _el(root, "projectlayers")
    for k, layer in enumerate(layers):
        tag = uuid.uuid5(uuid.NAMESPACE_URL, f"{k}:{layer['file']}").hex
        layer = {**layer, "id": f"{layer['name']}_{tag}"}  # QGIS's form of an id (a short one may be taken for another)
        f = FsPath(layer["file"]).resolve()
        rel = f.is_relative_to(path.parent.resolve())
        source = ("./" + os.path.relpath(f, path.parent.resolve())) if rel else str(f)
        if layer["type"] == "vector":
            source += f"|layername={layer['layer']}"
        _el(tree, "layer-tree-layer", id=layer["id"], name=layer["name"], source=source, providerKey="gdal" if layer["type"] == "raster" else "ogr",
            checked="Qt::Checked" if layer.get("visible", True) else "Qt::Unchecked", expanded="1")
        _maplayer(maps, layer, source)
    props = _el(root, "properties")
    _el(_el(props, "Paths"), "Absolute", "false", type="bool")
    qgs = "<!DOCTYPE qgis PUBLIC 'http://mrcc.com/qgis.dtd' 'SYSTEM'>\n" + ET.tostring(root, encoding="unicode") + "\n"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr(path.with_suffix(".qgs").name, qgs)
    return path


def raster_layer(tif, visible: bool = True, hillshade: bool = False) -> dict:
    """A raster of a project (:func:`write_project`), styled as its ``.qml`` beside it, or as a hillshade.

    Parameters
    ----------
    tif : path
        The GeoTIFF (with its ``.qml`` unless ``hillshade``).
    visible : bool, optional
        Checked in the layer tree.
    hillshade : bool, optional
        Drawn as a hillshade (a DEM).

    Returns
    -------
    dict
        The layer's entry.
    """
    import rasterio

    with rasterio.open(tif) as ds:
        crs = None if ds.crs is None else ds.crs.to_wkt()
    if hillshade:
        style = hillshade_pipe()
    else:
        style = ET.fromstring(FsPath(tif).with_suffix(".qml").read_text().split("\n", 1)[1]).find("pipe")
    name = "hillshade" if hillshade else FsPath(tif).stem
    return {"name": name, "file": str(tif), "type": "raster", "style": style, "crs": crs, "visible": visible}


def vector_layer(gpkg, layer: str, geometry: str, renderer: ET.Element, crs_wkt: str | None, visible: bool = True) -> dict:
    """A GeoPackage layer of a project (:func:`write_project`); its style is also stored in the file (:func:`store_layer_style`).

    Parameters
    ----------
    gpkg : path
        The GeoPackage.
    layer : str
        Its layer.
    geometry : str
        ``"Polygon"``, ``"Line"`` or ``"Point"``.
    renderer : xml.etree.ElementTree.Element
        Its ``<renderer-v2>``.
    crs_wkt : str or None
        Its CRS.
    visible : bool, optional
        Checked in the layer tree.

    Returns
    -------
    dict
        The layer's entry.
    """
    store_layer_style(gpkg, layer, renderer)
    return {"name": layer, "file": str(gpkg), "type": "vector", "layer": layer, "geometry": geometry, "style": renderer, "crs": crs_wkt,
            "visible": visible}


def _rows(d: dict) -> str:
    """Table rows of a mapping: nested mappings and lists as compact text."""
    import json

    out = []
    for k, v in d.items():
        text = v if isinstance(v, str) else json.dumps(v, default=str)
        out.append(f"<tr><th>{html.escape(str(k))}</th><td>{html.escape(text)}</td></tr>")
    return "\n".join(out)


def write_report(path, title: str, picture, sections: dict) -> FsPath:
    """A self-contained HTML report: the picture embedded (base64), then a table per section.

    Parameters
    ----------
    path : path
        The ``.html`` file.
    title : str
        Its title.
    picture : path
        A PNG, embedded in the page.
    sections : dict
        Section title -> mapping of rows (e.g. the summary, the settings, the provenance).

    Returns
    -------
    pathlib.Path
        The file written; it refers to no other file.
    """
    png = base64.b64encode(FsPath(picture).read_bytes()).decode()
    body = [f"<h1>{html.escape(title)}</h1>", f'<img alt="{html.escape(FsPath(picture).name)}" src="data:image/png;base64,{png}">']
    for name, rows in sections.items():
        body.append(f"<h2>{html.escape(name)}</h2>\n<table>\n{_rows(rows)}\n</table>")
    stamp = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    page = ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>" + html.escape(title) + "</title>\n<style>"
            "body{font-family:sans-serif;max-width:60em;margin:1em auto;padding:0 1em;color:#222}img{max-width:100%;border:1px solid #ccc}"
            "table{border-collapse:collapse;margin-bottom:1.5em}th,td{border:1px solid #ccc;padding:.2em .5em;text-align:left;vertical-align:top;"
            "font-size:90%}th{background:#f2f2f2;white-space:nowrap}td{word-break:break-word}</style></head>\n<body>\n" + "\n".join(body)
            + f"\n<p><small>written by runout, {stamp}</small></p>\n</body></html>\n")
    FsPath(path).write_text(page, encoding="utf-8")
    return FsPath(path)
