"""The algorithms of the "runout" provider: each builds a runout command line from its parameters,
runs it (:mod:`.runner`) and loads the styled outputs it wrote (their .qml and layer_styles)."""

import os

from qgis.core import (QgsProcessing, QgsProcessingAlgorithm, QgsProcessingContext, QgsProcessingException, QgsProcessingParameterDefinition,
                       QgsProcessingParameterField, QgsProcessingParameterFile, QgsProcessingParameterFolderDestination,
                       QgsProcessingParameterNumber, QgsProcessingParameterRasterLayer, QgsProcessingParameterString,
                       QgsProcessingParameterVectorLayer)

from . import runner


def _file_of(layer, what):
    """The file (and layer name) of a file-based layer: ``path|layername=NAME`` -> (path, NAME)."""
    if layer is None:
        return None, None
    src = layer.source()
    path, _, rest = src.partition("|")
    name = rest.split("layername=", 1)[1].split("|")[0] if "layername=" in rest else None
    if not os.path.exists(path):
        raise QgsProcessingException(f"{what} {layer.name()!r} is not a file ({src}): save it to a GeoPackage or GeoTIFF first")
    return path, name


class RunoutAlgorithm(QgsProcessingAlgorithm):
    """What the algorithms share: the runout command, the declared parameters as --set, and loading outputs."""

    NAME = ""
    TITLE = ""
    HELP = ""
    LOAD = ()  # (file in the output folder, layer name) loaded into the project when the algorithm ends
    SETS = True  # the declared parameters as optional --set values

    def name(self):
        return self.NAME

    def displayName(self):  # noqa: N802
        return self.TITLE

    def shortHelpString(self):  # noqa: N802
        return self.HELP

    def createInstance(self):  # noqa: N802
        return type(self)()

    def flags(self):
        return super().flags() | QgsProcessingAlgorithm.FlagNoThreading

    def add_sets(self):
        """One optional number per declared parameter (``runout params --json``: unit and range), given as ``--set NAME=VALUE``."""
        for p in runner.declaration():
            if p["name"] in ("theta", "alpha", "L"):
                continue  # the two planes' path parameters: a DEM case has its own path
            lo, hi = p.get("lo"), p.get("hi")
            param = QgsProcessingParameterNumber(f"SET_{p['name']}", f"{p['name']} [{p['unit']}] {p['range']}: {p['meaning']}",
                                                 QgsProcessingParameterNumber.Double, None, True, -1e300 if lo is None else lo,
                                                 1e300 if hi is None else hi)
            param.setFlags(param.flags() | QgsProcessingParameterDefinition.FlagAdvanced)
            self.addParameter(param)

    def set_args(self, parameters, context):
        args = []
        for p in runner.declaration():
            key = f"SET_{p['name']}"
            if key in parameters and parameters[key] is not None and parameters[key] != "":
                args += ["--set", f"{p['name']}={self.parameterAsDouble(parameters, key, context)!r}"]
        return args

    def case_arg(self, parameters, context):
        case = self.parameterAsFile(parameters, "CASE", context)
        if not case:
            raise QgsProcessingException("give the case: a folder written by the Site algorithm (runout site), or a case.toml")
        return case

    def execute_runout(self, args, out, context, feedback):
        try:
            stdout = runner.run(args, feedback)
        except runner.RunoutError as exc:
            raise QgsProcessingException(str(exc))
        for f, name in self.LOAD:
            path = os.path.join(out, f)
            if os.path.exists(path.split("|")[0]):
                context.addLayerToLoadOnCompletion(path, QgsProcessingContext.LayerDetails(name, context.project(), name))
        return stdout


class SiteAlgorithm(RunoutAlgorithm):
    """``runout site``: a DEM and release polygons -> a case folder."""

    NAME, TITLE = "site", "Site (DEM + release polygons -> case folder)"
    HELP = ("Rasterises the release polygons onto the DEM's cells (reprojected to its CRS), states the volume and writes a case folder: "
            "case.toml with every parameter, release.tif, site.png, site.qgz. Give the thickness as a field, one value, or a failure surface.")
    LOAD = (("release.tif", "release"),)

    def initAlgorithm(self, config=None):  # noqa: N802
        self.addParameter(QgsProcessingParameterRasterLayer("DEM", "DEM (projected CRS, metres)"))
        self.addParameter(QgsProcessingParameterVectorLayer("RELEASE", "Release polygons", [QgsProcessing.TypeVectorPolygon]))
        self.addParameter(QgsProcessingParameterField("THICKNESS_FIELD", "Thickness field [m]", None, "RELEASE", QgsProcessingParameterField.Numeric,
                                                      optional=True))
        self.addParameter(QgsProcessingParameterNumber("THICKNESS", "Or one thickness [m]", QgsProcessingParameterNumber.Double, None, True, 0.0))
        self.addParameter(QgsProcessingParameterRasterLayer("SURFACE", "Or a failure surface (thickness = DEM - surface)", optional=True))
        self.addParameter(QgsProcessingParameterVectorLayer("ERODIBLE", "Erodible zones", [QgsProcessing.TypeVectorPolygon], optional=True))
        self.addParameter(QgsProcessingParameterField("DEPTH_FIELD", "Erodible depth field [m]", None, "ERODIBLE", QgsProcessingParameterField.Numeric,
                                                      optional=True))
        self.addParameter(QgsProcessingParameterFolderDestination("OUTPUT", "Case folder"))

    def processAlgorithm(self, parameters, context, feedback):  # noqa: N802
        dem, _ = _file_of(self.parameterAsRasterLayer(parameters, "DEM", context), "the DEM")
        rel, rel_layer = _file_of(self.parameterAsVectorLayer(parameters, "RELEASE", context), "the release layer")
        out = self.parameterAsString(parameters, "OUTPUT", context)
        args = ["site", out, "--dem", dem, "--release", rel] + (["--layer", rel_layer] if rel_layer else [])
        field = self.parameterAsString(parameters, "THICKNESS_FIELD", context)
        surface = self.parameterAsRasterLayer(parameters, "SURFACE", context)
        if field:
            args += ["--thickness-field", field]
        elif parameters.get("THICKNESS") not in (None, ""):
            args += ["--thickness", repr(self.parameterAsDouble(parameters, "THICKNESS", context))]
        elif surface is not None:
            args += ["--surface", _file_of(surface, "the failure surface")[0]]
        ero = self.parameterAsVectorLayer(parameters, "ERODIBLE", context)
        if ero is not None:
            path, name = _file_of(ero, "the erodible layer")
            args += ["--erodible", path, "--depth-field", self.parameterAsString(parameters, "DEPTH_FIELD", context)]
            args += ["--erodible-layer", name] if name else []
        feedback.pushInfo(self.execute_runout(args, out, context, feedback))
        return {"OUTPUT": out, "CASE": os.path.join(out, "case.toml")}


class RunAlgorithm(RunoutAlgorithm):
    """``runout run``: the lumped mass along the path of a case."""

    NAME, TITLE = "run", "Run along the path"
    HELP = "Runs the case along its path (runout run): the summary table, the profile picture and the path layer."
    LOAD = (("path.gpkg|layername=path", "path"), ("path.gpkg|layername=points", "start and stops"))

    def initAlgorithm(self, config=None):  # noqa: N802
        self.addParameter(QgsProcessingParameterFile("CASE", "Case folder", QgsProcessingParameterFile.Folder))
        self.addParameter(QgsProcessingParameterString("MODEL", "Rheology (general, coulomb, voellmy, all, or a plugin's)", "all"))
        self.add_sets()
        self.addParameter(QgsProcessingParameterFolderDestination("OUTPUT", "Output folder"))

    def processAlgorithm(self, parameters, context, feedback):  # noqa: N802
        out = self.parameterAsString(parameters, "OUTPUT", context)
        args = ["run", self.case_arg(parameters, context), "--model", self.parameterAsString(parameters, "MODEL", context), "--out", out]
        feedback.pushInfo(self.execute_runout(args + self.set_args(parameters, context), out, context, feedback))
        return {"OUTPUT": out, "PROFILE": os.path.join(out, "profile.png")}


class MapAlgorithm(RunoutAlgorithm):
    """``runout map``: the probability that a runout reaches each cell."""

    NAME, TITLE = "map", "Hazard map"
    HELP = "The hazard map of a case (runout map): p_reach, p_deposit, speed and arrival GeoTIFFs, zones, map.qgz and report.html."
    LOAD = (("p_reach.tif", "p_reach"), ("zones.gpkg|layername=zones", "zones"))

    def initAlgorithm(self, config=None):  # noqa: N802
        self.addParameter(QgsProcessingParameterFile("CASE", "Case folder", QgsProcessingParameterFile.Folder))
        self.addParameter(QgsProcessingParameterString("MODEL", "Rheology", "general"))
        self.addParameter(QgsProcessingParameterString("SOLVER", "Members: routed (lumped blocks) or flow (depth-averaged)", "routed"))
        self.addParameter(QgsProcessingParameterNumber("N", "Members", QgsProcessingParameterNumber.Integer, 1000, False, 1))
        self.addParameter(QgsProcessingParameterNumber("SEED", "Seed", QgsProcessingParameterNumber.Integer, 0, False, 0))
        self.addParameter(QgsProcessingParameterNumber("WORKERS", "Worker processes (0: the cores)", QgsProcessingParameterNumber.Integer, 0, False, 0))
        self.add_sets()
        self.addParameter(QgsProcessingParameterFolderDestination("OUTPUT", "Output folder"))

    def processAlgorithm(self, parameters, context, feedback):  # noqa: N802
        out = self.parameterAsString(parameters, "OUTPUT", context)
        args = ["map", self.case_arg(parameters, context), "--model", self.parameterAsString(parameters, "MODEL", context),
                "--n", self.parameterAsInt(parameters, "N", context), "--seed", self.parameterAsInt(parameters, "SEED", context), "--out", out]
        solver = self.parameterAsString(parameters, "SOLVER", context)
        if solver and solver != "routed":
            args += ["--solver", solver]
        workers = self.parameterAsInt(parameters, "WORKERS", context)
        args += ["--workers", workers] if workers else []
        feedback.pushInfo(self.execute_runout(args + self.set_args(parameters, context), out, context, feedback))
        return {"OUTPUT": out, "P_REACH": os.path.join(out, "p_reach.tif"), "PROJECT": os.path.join(out, "map.qgz"),
                "REPORT": os.path.join(out, "report.html")}


class FlowAlgorithm(RunoutAlgorithm):
    """``runout flow``: the depth-averaged flow of a case on its DEM."""

    NAME, TITLE = "flow", "Flow (depth-averaged)"
    HELP = "The depth-averaged flow of a case on its grid (runout flow): h_max, v_max, p_max, h_final and arrival GeoTIFFs, flow.qgz."
    LOAD = (("h_max.tif", "h_max"), ("v_max.tif", "v_max"))

    def initAlgorithm(self, config=None):  # noqa: N802
        self.addParameter(QgsProcessingParameterFile("CASE", "Case folder", QgsProcessingParameterFile.Folder))
        self.addParameter(QgsProcessingParameterString("MODEL", "Rheology", "coulomb"))
        self.addParameter(QgsProcessingParameterNumber("T_END", "Longest simulated time [s]", QgsProcessingParameterNumber.Double, 300.0, False, 0.0))
        self.add_sets()
        self.addParameter(QgsProcessingParameterFolderDestination("OUTPUT", "Output folder"))

    def processAlgorithm(self, parameters, context, feedback):  # noqa: N802
        out = self.parameterAsString(parameters, "OUTPUT", context)
        args = ["flow", self.case_arg(parameters, context), "--model", self.parameterAsString(parameters, "MODEL", context),
                "--t-end", repr(self.parameterAsDouble(parameters, "T_END", context)), "--out", out]
        feedback.pushInfo(self.execute_runout(args + self.set_args(parameters, context), out, context, feedback))
        return {"OUTPUT": out, "H_MAX": os.path.join(out, "h_max.tif"), "PROJECT": os.path.join(out, "flow.qgz")}


class PredictAlgorithm(RunoutAlgorithm):
    """``runout predict``: the runout of a case from the posterior of a back-analysis."""

    NAME, TITLE = "predict", "Predict from a posterior"
    HELP = "Posterior-predictive runout of the case (runout predict --posterior DIR): P10/P50/P90 of the outputs, an ensemble folder."

    def initAlgorithm(self, config=None):  # noqa: N802
        self.addParameter(QgsProcessingParameterFile("CASE", "Case folder", QgsProcessingParameterFile.Folder))
        self.addParameter(QgsProcessingParameterFile("POSTERIOR", "Back-analysis folder (runout backanalyze)", QgsProcessingParameterFile.Folder))
        self.addParameter(QgsProcessingParameterNumber("N", "Members", QgsProcessingParameterNumber.Integer, 2000, False, 1))
        self.addParameter(QgsProcessingParameterNumber("SEED", "Seed", QgsProcessingParameterNumber.Integer, 0, False, 0))
        self.addParameter(QgsProcessingParameterFolderDestination("OUTPUT", "Output folder"))

    def processAlgorithm(self, parameters, context, feedback):  # noqa: N802
        out = self.parameterAsString(parameters, "OUTPUT", context)
        args = ["predict", self.case_arg(parameters, context), "--posterior", self.parameterAsFile(parameters, "POSTERIOR", context),
                "--n", self.parameterAsInt(parameters, "N", context), "--seed", self.parameterAsInt(parameters, "SEED", context), "--out", out]
        feedback.pushInfo(self.execute_runout(args, out, context, feedback))
        return {"OUTPUT": out}


ALGORITHMS = (SiteAlgorithm, RunAlgorithm, MapAlgorithm, FlowAlgorithm, PredictAlgorithm)
