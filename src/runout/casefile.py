"""Case files: a TOML file that names a base case, overrides materials at its top level and the path in a ``[path]`` table.

::

    case = "paper-fig8"
    phi_b = 20.0
    d_w = "dry"         # or "saturated", or a depth in m

    [path]
    kind = "planes"     # the paper's two planes (Fig. 1); "profile", "dem" (runout.paths)
    theta = 30.0        # deg
    alpha = 5.0         # deg
    L = 1200.0          # m

    [[entrainment]]     # optional, one table per erodible zone (runout.entrainment)
    start = 0.0         # m, horizontal position of the centroid, as front_x_m
    end = 800.0
    E_s = 3e-4          # 1/m; or final_volume (m^3); max_depth (m), saturated (bool)

An unknown key is an error.  ``extra`` (``--set``) overrides the file's values before they
are validated, so that it can correct one.
"""

from __future__ import annotations

from pathlib import Path as FsPath
from typing import Any, Mapping

from .builtin_cases import CASES, DEFAULT_CASE, get_case
from .params import ALL_PARAMETERS, PLANES_PARAMETERS, ParameterError, PARAMETERS
from .scenario import Scenario

# the case file of a case folder (``runout site``): a command given the folder reads it
CASE_FILE = "case.toml"


def load_toml(path: str | FsPath, extra: Mapping[str, Any] | None = None) -> Scenario:
    """The scenario of a case file (module docstring).

    Parameters
    ----------
    path : str or pathlib.Path
        The case file (TOML).
    extra : mapping, optional
        Flat parameter values in user units (angles [deg], lengths [m]) that override the
        file's (``--set``), before they are checked.

    Returns
    -------
    Scenario
        The base case's scenario changed by the file: its path, parameters and erodible zones.

    Raises
    ------
    runout.params.ParameterError
        One line naming the file, the key and what it takes.
    """
    from .io import read_toml
    from .paths import from_table, parameters_of, zones_of

    path = FsPath(path)
    where = f"{str(path)!r}"
    data = read_toml(path, "case file")
    from .runfolder import check_inputs

    check_inputs(path, data)  # a run's inputs.toml that lost what the run wrote is refused
    extra = dict(extra or {})
    base_name = data.pop("case", DEFAULT_CASE)
    if not isinstance(base_name, str):
        raise ParameterError(f"'case' in {where} must be a case name string; built-in cases: {', '.join(CASES)}")
    base = get_case(base_name).scenario()
    path_table = data.pop("path", None)
    zones = data.pop("entrainment", None)
    settings = data.pop("map", {})  # the settings of runout map, read there (runout.maps.MapSettings)
    if not isinstance(settings, dict):
        raise ParameterError(f"{where}: map = {settings!r} must be a [map] table of runout map's settings (docs/maps.md)")
    for k in data:
        if k in PLANES_PARAMETERS:
            raise ParameterError(f"{where}: {k!r} is a parameter of the path: give it in the [path] table (kind = \"planes\")")
        if k not in PARAMETERS:
            raise ParameterError(f"{where}: unknown parameter {k!r}; a case file takes case, [path] and the parameters {', '.join(PARAMETERS)}")
    for k, v in list(data.items()) + list(path_table.items() if isinstance(path_table, dict) else []):
        if isinstance(v, str) and k in ALL_PARAMETERS and v.strip().lower() != "none" and v.strip().lower() not in ALL_PARAMETERS[k].words:
            words = "".join(f', "{w}"' for w in ALL_PARAMETERS[k].words)
            raise ParameterError(f"{where}: {k} = {v!r} is a string; give a number{words} (or \"none\" to unset an optional parameter)")
    overrides = {**data, **{k: v for k, v in extra.items() if k not in PLANES_PARAMETERS}}
    path_extra = {k: v for k, v in extra.items() if k in PLANES_PARAMETERS}
    if zones is not None:
        from dataclasses import replace

        from .entrainment import zones_from_tables

        base = replace(base, entrainment=zones_from_tables(zones, where))
    if path_table is None:
        return base.replace(**overrides, **path_extra)
    takes = parameters_of(path_table, f"{where} [path]", base.path)
    own = {k: v for k, v in path_extra.items() if k in takes}  # --set corrects the [path] table's own parameters before they are checked
    path_obj, block = from_table({**path_table, **own} if own else path_table, f"{where} [path]", path.parent, base.path)
    params = base.params.replace(**{**block, **overrides})
    own_zones = zones_of(path_obj)
    if own_zones and zones is not None:
        raise ParameterError(f"{where}: give the erodible zones one way: [[entrainment]] tables or the path's erodible depth "
                             "(a profile's erodible_depth column, a DEM case's erodible_depth raster), not both")
    scenario = Scenario(path_obj, params, own_zones or base.entrainment)
    rest = {k: v for k, v in path_extra.items() if k not in own}
    return scenario.replace(**rest) if rest else scenario
