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

    [observed]          # optional: what was observed of the event (observations), as a built-in case's
    crown_to_front_horizontal_m = 1620.0                          # a number, in the output's unit
    entrained_m3 = { value = 5126.0, origin = "the DoD's erosion" }  # or a value with its origin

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
    data.pop("observed", None)  # the observations, read by observations() (runout calibrate --likelihood), not inputs of a run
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


def observations(case: str | FsPath) -> dict[str, tuple[Any, str]]:
    """What was observed of a case: a built-in case's ``[observed]`` table, or a case file's.

    A case file's ``[observed]`` table gives each quantity as a number (or a list of numbers,
    e.g. the along-path balance's bins), in the unit of its name's suffix, or as a table
    ``{ value = ..., origin = "..." }`` as the built-in cases do.  A case file does not inherit
    the observations of the case it names: they are of its own event.

    Parameters
    ----------
    case : str or pathlib.Path
        A built-in case name (``runout cases``), a case file (``.toml``) or a case folder
        holding one (:data:`CASE_FILE`).

    Returns
    -------
    dict of str to (value, str)
        Quantity -> ``(value, origin)`` (empty: nothing observed).

    Raises
    ------
    runout.params.ParameterError
        Not a built-in case or a case file; an ``[observed]`` entry that is not a finite number,
        a list of them, or a ``{value, origin}`` table (one line naming the file and the key).
    """
    import math

    from .io import read_toml

    if isinstance(case, str) and case in CASES:
        return dict(get_case(case).observed)
    path = FsPath(case)
    if path.is_dir() and (path / CASE_FILE).is_file():
        path = path / CASE_FILE
    if path.suffix != ".toml" or not path.is_file():
        raise ParameterError(f"case {str(case)!r}: not a built-in case ({', '.join(CASES)}) nor a case file (.toml)")
    table = read_toml(path, "case file").get("observed", {})
    where = f"{str(path)!r} [observed]"
    if not isinstance(table, dict):
        raise ParameterError(f"{where}: give the observations as a table of NAME = VALUE")
    out = {}
    for key, entry in table.items():
        value, origin = entry, f"the case file {path}"
        if isinstance(entry, dict):
            if set(entry) - {"value", "origin"} or "value" not in entry or not isinstance(entry.get("origin", ""), str):
                raise ParameterError(f"{where}: {key} = {entry!r}: a table takes value and origin (a string)")
            value, origin = entry["value"], entry.get("origin", origin)
        items = value if isinstance(value, list) else [value]
        if not items or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in items):
            raise ParameterError(f"{where}: {key} = {value!r} must be a finite number or a list of them")
        out[key] = (value, origin)
    return out
