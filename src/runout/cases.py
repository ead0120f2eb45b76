"""Built-in named cases, each number with its origin, scenarios (a path and the materials), TOML case files.

A TOML file names a base case (optional, default ``paper-fig8``), overrides any material,
block or run parameter at the top level and the path in a ``[path]`` table; an unknown
key is an error::

    case = "paper-fig8"
    phi_b = 20.0
    d_w = 25.0

    [path]
    kind = "planes"     # the paper's two planes (Fig. 1)
    theta = 30.0        # deg
    alpha = 5.0         # deg
    L = 1200.0          # m
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from pathlib import Path as FsPath
from typing import Any, Mapping

import numpy as np

from .geometry import Profile, planes
from .params import ALL_SPECS, PLANES_SPECS, ParameterError, Params, check_planes

PAPER = "the paper (Modeling of runout length of high-speed granular masses)"
NOTES = "default of docs/modelling-choices.md"
OURS = "our choice (README, modelling choices)"


@dataclass(frozen=True)
class Planes:
    """A path of the paper's two planes (Fig. 1) in user units: ``theta``, ``alpha`` [deg], ``L`` [m]."""

    theta: float = PLANES_SPECS["theta"].default
    alpha: float = PLANES_SPECS["alpha"].default
    L: float = PLANES_SPECS["L"].default
    kind = "planes"

    def values(self) -> dict[str, float]:
        return {"theta": self.theta, "alpha": self.alpha, "L": self.L}

    def profile(self, l: float) -> Profile:
        """The two planes as a :class:`runout.geometry.Profile` (angles converted here, once)."""
        return planes(math.radians(self.theta), math.radians(self.alpha), self.L, l)


@dataclass(frozen=True)
class ProfilePath:
    """A path given as a terrain profile: points ``(x, z)`` [m] (horizontal distance,
    elevation), the initial centroid at path coordinate ``start`` [m] (arc length from the
    first point), the centripetal load at bends on or off, the toe (where
    ``front_beyond_toe_m`` is measured; default the lowest point)."""

    x: tuple
    z: tuple
    start: float
    curvature: bool = True
    toe: float | None = None
    source: str = ""
    kind = "profile"

    def values(self) -> dict:
        return {}

    def profile(self, l: float) -> Profile:
        return Profile.from_points(np.array(self.x), np.array(self.z), toe=self.toe, start=self.start,
                                   description=f"profile {self.source}" if self.source else "profile", curvature=self.curvature)

    def check(self, l: float) -> None:
        """The block must lie on the profile at the start."""
        prof = self.profile(l)
        where = f" of {self.source!r}" if self.source else ""
        s_end = float(prof.s[-1])
        if l > s_end:
            raise ParameterError(f"the block (l = {l:g} m) is longer than the path{where} ({s_end:.6g} m along the profile)")
        if not (0.5 * l <= self.start <= s_end - 0.5 * l):
            raise ParameterError(f"[path] start = {self.start:g} m is outside the path{where}: with l = {l:g} m it must lie in "
                                 f"[{0.5 * l:g}, {s_end - 0.5 * l:.6g}] m (arc length from the first point)")
        if self.toe is not None and not (0.0 <= self.toe <= s_end):
            raise ParameterError(f"[path] toe = {self.toe:g} m is outside the path{where}: [0, {s_end:.6g}] m")


@dataclass(frozen=True)
class DemPath(ProfilePath):
    """A profile cut from a DEM along a plan path (:mod:`runout.terrain`): the plan
    coordinates ``E, N`` [m] of its vertices and the files it came from, for the map and the
    vector outputs."""

    E: tuple = ()
    N: tuple = ()
    dem: str = ""
    release: str = ""
    crs: str | None = None
    kind = "dem"


@dataclass(frozen=True)
class Scenario:
    """What one run needs: a path and the material, block and run parameters.

    For a two-plane path, ``theta``, ``alpha`` and ``L`` act like parameters: :meth:`replace`
    and :attr:`values` take and give them with the others.
    """

    path: Planes
    params: Params

    def __post_init__(self):
        if isinstance(self.path, Planes):
            v = check_planes(self.path.values(), self.params.l)
            object.__setattr__(self, "path", Planes(**v))
        elif isinstance(self.path, ProfilePath):
            self.path.check(self.params.l)

    @classmethod
    def from_values(cls, values: Mapping[str, Any] | None = None, base: "Scenario | None" = None) -> "Scenario":
        """``base`` (default: the default path and parameters) with flat overrides ``values``."""
        base = base or cls(Planes(), Params())
        return base.replace(**dict(values or {}))

    def replace(self, **changes: Any) -> "Scenario":
        path_changes = {k: v for k, v in changes.items() if k in PLANES_SPECS}
        path = self.path
        if path_changes:
            if not isinstance(path, Planes):
                raise ParameterError(f"parameters {', '.join(map(repr, path_changes))} belong to a two-plane path; this case runs on another path")
            path = Planes(**check_planes({**path.values(), **path_changes}, 0.0))
        mat = {k: v for k, v in changes.items() if k not in PLANES_SPECS}
        return type(self)(path, self.params.replace(**mat) if mat else self.params)

    @property
    def values(self) -> dict[str, Any]:
        """Flat user values: the path's parameters (two planes) and the materials."""
        return {**(self.path.values() if isinstance(self.path, Planes) else {}), **self.params.values}

    def profile(self) -> Profile:
        return self.path.profile(self.params.l)

    def si(self):
        return self.params.si()

    def derived(self):
        return self.params.derived()

    def __getattr__(self, name: str):
        if name in ("path", "params"):
            raise AttributeError(name)
        values = self.values
        if name in values:
            return values[name]
        raise AttributeError(name)


@dataclass(frozen=True)
class Case:
    name: str
    description: str
    values: dict[str, tuple[Any, str]]  # name -> (value, origin); the two planes' theta, alpha, L among them
    observed: dict[str, tuple[float, str]] = field(default_factory=dict)
    dem_table: dict | None = None  # a [path] table of kind "dem", files in the package's data folder

    def scenario(self) -> Scenario:
        if self.dem_table is not None:
            return _dem_case_scenario(self.name)
        return Scenario.from_values({k: v for k, (v, _) in self.values.items()})


DATA = FsPath(__file__).resolve().parent / "data"


@functools.lru_cache(maxsize=None)
def _dem_case_scenario(name: str) -> Scenario:
    """A built-in DEM case's scenario (the path traced once per process)."""
    case = CASES[name]
    path, block = dem_path_from_table(DATA / "case.toml", case.dem_table)
    mat = {k: v for k, (v, _) in case.values.items() if k not in ("H", "Omega", "l")}
    return Scenario(path, Params.from_mapping({**mat, **block}))


_FIG8 = {
    "theta": (30.0, PAPER + ", Figs. 8-10"),
    "alpha": (0.0, PAPER + ", Figs. 8-10"),
    "L": (1000.0, PAPER + ", Figs. 8-10"),
    "gamma_w": (10000.0, PAPER + ", Figs. 8-10 (10 kN/m3)"),
    "rho_b": (2105.0, PAPER + ", Figs. 8-10"),
    "d_w": (0.0, PAPER + ", Figs. 8-10 (saturated)"),
    "H": (25.0, PAPER + ", Figs. 8-10"),
    "Omega": (750.0, PAPER + ", Figs. 8-10 (V = 18750 m3, m = 4e7 kg follow)"),
    "l": (100.0, PAPER + ", Figs. 8-10"),
    "phi_b": (18.0, PAPER + ", Figs. 8-10"),
    "d_p": (0.05, PAPER + ", Figs. 8-10"),
    "e": (0.3, PAPER + ", Figs. 8-10"),
    "beta": (1.75, PAPER + ", Figs. 8-10 (k = 0.7)"),
    "Mbar": (8e4, PAPER + ", Figs. 8-10, V-M"),
}

_PARAM = {
    "theta": (38.0, PAPER + ", Table 1 / Figs. 2-7"),
    "alpha": (0.0, PAPER + ", Table 1 / Figs. 2-7"),
    "L": (1000.0, PAPER + ", Table 1 / Figs. 2-7"),
    "phi_b": (18.0, PAPER + ", Table 1 / Figs. 2-7"),
    "l": (300.0, PAPER + ", Table 1 / Figs. 2-7"),
    "Omega": (15000.0, PAPER + ", Table 1 / Figs. 2-7"),
    "H": (35.0, PAPER + ", Table 1 / Figs. 2-7"),
    "d_p": (0.1, PAPER + ", Table 1 / Figs. 2-5"),
    "d_w": (0.0, PAPER + ", Table 1 / Figs. 2-7 (U != 0)"),
    "rho_b": (2105.0, PAPER + " (used throughout)"),
    "gamma_w": (10000.0, PAPER + " (used throughout)"),
    "e": (0.3, PAPER + ", Table 1 first row"),
    "beta": (1.75, PAPER + ", Table 1 first row (k = 0.7)"),
}

_VOLUME = {
    "L": (1630.0, PAPER + ", Fig. 11"),
    "theta": (30.0, PAPER + ", Fig. 11"),
    "alpha": (-15.0, PAPER + ", Fig. 11"),
    "phi_b": (18.0, PAPER + ", Fig. 11"),
    "d_p": (0.05, PAPER + ", Fig. 11"),
    "d_w": (0.0, PAPER + ", Fig. 11"),
    "gamma_w": (10000.0, PAPER + ", Fig. 11"),
    "rho_b": (2105.0, PAPER + ", Fig. 11"),
    "H": (25.0, OURS + ": the paper gives no H, Omega, l for Fig. 11; base of the Fig. 8 case"),
    "Omega": (750.0, OURS + ": base of the Fig. 8 case"),
    "l": (100.0, OURS + ": base of the Fig. 8 case"),
    "e": (0.3, PAPER + " (used throughout)"),
    "beta": (1.75, PAPER + " (used throughout)"),
    "Mbar": (8e4, OURS + ": the Fig. 8 value, the paper gives none for Fig. 11"),
}


def _frank() -> Case:
    """Two-plane reduction of the 1903 Frank slide (docs/cases.md)."""
    V = 30e6  # m3, Cruden & Hungr (1986)
    drop_total = 760.0  # m, crown to distal end (Mitchell et al. 2019 compilation)
    horizontal_total = 3080.0  # m, crown to distal end (same)
    runup = 120.0  # m, run-up on the opposite valley wall (docs/cases.md)
    theta = 30.0  # deg, face from crown to valley floor (docs/cases.md)
    width = 1000.0  # m, source width about 1 km
    l = 500.0  # m, our choice: the debris sheet length at the start of the runout
    Omega = width * l
    H = V / Omega  # 60 m
    relief = drop_total + runup  # crown above the valley floor (the toe)
    th = math.radians(theta)
    # crown = upper rear corner of the block: (L + l/2) sin(theta) + H cos(theta) = relief
    L = (relief - H * math.cos(th)) / math.sin(th) - 0.5 * l
    h_crown_to_toe = (L + 0.5 * l) * math.cos(th) + H * math.sin(th)
    h_beyond = horizontal_total - h_crown_to_toe
    alpha = math.degrees(math.atan2(runup, h_beyond))
    front_obs = math.hypot(h_beyond, runup)
    src_geo = "derived: crown 880 m above the valley floor (760 m drop + 120 m run-up), 3080 m horizontal"
    values = {
        "theta": (theta, "docs/cases.md: a face of about 30 deg from crown to valley floor"),
        "alpha": (alpha, src_geo + f"; the counterslope rises 120 m over {h_beyond:.0f} m"),
        "L": (L, src_geo + "; the crown is the upper rear corner of the block"),
        "l": (l, OURS + "; source face 425 m high on about 45 deg gives 600 m of slope"),
        "Omega": (Omega, "source width about 1 km (docs/cases.md) times l"),
        "H": (H, "V / Omega with V = 30e6 m3 (Cruden & Hungr 1986)"),
        "rho_b": (2105.0, PAPER + ", Frank back analysis"),
        "d_p": (0.05, PAPER + ", Frank back analysis"),
        "d_w": (0.0, PAPER + ", Frank back analysis"),
        "gamma_w": (10000.0, PAPER + ", Frank back analysis"),
        "e": (0.3, PAPER + ", Frank back analysis"),
        "beta": (1.75, PAPER + ", Frank back analysis"),
        "phi_b": (18.0, OURS + ": Table 2 of the paper is missing; the value used in all its other cases"),
        "Mbar": (1.5e7, PAPER + ", Frank back analysis, V-M"),
    }
    observed = {
        "reach_angle_deg": (math.degrees(math.atan2(drop_total, horizontal_total)), "760 m / 3080 m (Mitchell et al. 2019 compilation)"),
        "front_beyond_toe_m": (front_obs, "distal end 120 m up the counterslope, from the geometry above"),
        "horizontal_m_crown_to_distal": (horizontal_total, "Mitchell et al. 2019 compilation"),
        "duration_s": (100.0, "about 100 s (docs/cases.md)"),
    }
    return Case(
        "frank-1903",
        "Frank slide 1903, Turtle Mountain: two-plane reduction (30 deg face, gentle counterslope rising 120 m)",
        values,
        observed,
    )


def _frank_dem() -> Case:
    """The 1903 Frank slide on its DEM and release raster (data/frank-dem/SOURCE.md)."""
    two = _frank()
    values = {k: v for k, v in two.values.items() if k not in ("theta", "alpha", "L", "l", "Omega", "H")}
    src = "from the release raster (data/frank-dem, tilupy, CeCILL-C), see docs/cases.md"
    values.update({"H": (None, src), "Omega": (None, src), "l": (None, src)})
    observed = {
        "crown_to_front_horizontal_m": (3080.0, "Mitchell et al. 2019 compilation"),
        "fall_height_m": (760.0, "Mitchell et al. 2019 compilation"),
        "duration_s": (100.0, "about 100 s (Cruden & Hungr 1986, as compiled)"),
        "runup_m": (120.0, "about 120 m up the opposite valley side"),
    }
    table = {"kind": "dem", "dem": "frank-dem/Frankslide_topography.asc", "release": "frank-dem/Frankslide_pile.asc", "curvature": True}
    return Case("frank-1903-dem", "Frank slide 1903 on its DEM: path traced from the release mass down the valley and up the opposite side", values,
                observed, table)


CASES: dict[str, Case] = {
    c.name: c
    for c in [
        Case("paper-fig8", "Model comparison of the paper, Figs. 8-10 (default case)", _FIG8),
        Case("paper-param", "Parametric study of the paper, Table 1 and Figs. 2-7 (base: e = 0.3, beta = 1.75, d_p = 0.1 m)", _PARAM),
        Case("paper-volume", "Volume study of the paper, Fig. 11 (base volume; H, Omega, l our choice)", _VOLUME),
        _frank(),
        _frank_dem(),
    ]
}

DEFAULT_CASE = "paper-fig8"


def get_case(name: str) -> Case:
    try:
        return CASES[name]
    except KeyError:
        raise ParameterError(f"unknown case {name!r}; built-in cases: {', '.join(CASES)}") from None


def load_toml(path: str | FsPath, extra: Mapping[str, Any] | None = None) -> Scenario:
    """A scenario from a TOML file: optional ``case = NAME``, parameter overrides, ``[path]``;
    ``extra`` (e.g. ``--set``) overrides the file's values before they are validated, so
    that it can correct one."""
    from .io import read_toml

    path = FsPath(path)
    data = read_toml(path, "case file")
    extra = dict(extra or {})
    base_name = data.pop("case", DEFAULT_CASE)
    if not isinstance(base_name, str):
        raise ParameterError(f"'case' in {str(path)!r} must be a case name string; built-in cases: {', '.join(CASES)}")
    base = get_case(base_name).scenario()
    path_table = data.pop("path", None)
    for k in data:
        if k in PLANES_SPECS:
            raise ParameterError(f"{str(path)!r}: {k!r} is a parameter of the path: give it in the [path] table (kind = \"planes\")")
    overrides = dict(data)
    for k, v in list(overrides.items()) + list((path_table or {}).items() if isinstance(path_table, dict) else []):
        if isinstance(v, str) and k in ALL_SPECS and v.strip().lower() != "none":
            raise ParameterError(f"{str(path)!r}: {k} = {v!r} is a string; give a number (or \"none\" to unset an optional parameter)")
    overrides.update({k: v for k, v in extra.items() if k not in PLANES_SPECS})
    planes_extra = {k: v for k, v in extra.items() if k in PLANES_SPECS}
    if planes_extra and isinstance(path_table, dict) and path_table.get("kind", "profile" if "profile" in path_table else "planes") == "planes":
        path_table = {**path_table, **planes_extra}
    else:
        overrides.update(planes_extra)  # the base case's planes; on another path, Params refuses them by name
    if path_table is not None:
        if not isinstance(path_table, dict):
            raise ParameterError(f"{str(path)!r}: 'path' must be a table, [path]")
        if set(path_table) == {"curvature"} and isinstance(base.path, ProfilePath):
            # the base case's own profile, with the centripetal load switched
            if not isinstance(path_table["curvature"], bool):
                raise ParameterError(f"{str(path)!r} [path]: curvature must be true or false; got {path_table['curvature']!r}")
            import dataclasses

            return Scenario(dataclasses.replace(base.path, curvature=path_table["curvature"]), base.params.replace(**overrides))
        kind = path_table.get("kind", "profile" if "profile" in path_table else "planes")
        if kind == "profile":
            return Scenario(_profile_path(path, path_table), base.params.replace(**overrides))
        if kind == "dem":
            dem_path, block = dem_path_from_table(path, path_table)
            return Scenario(dem_path, base.params.replace(**{**block, **overrides}))
        if kind != "planes":
            raise ParameterError(f"{str(path)!r}: [path] kind = {kind!r}; the known kinds: 'planes', 'profile', 'dem'")
        extra = set(path_table) - {"kind", *PLANES_SPECS}
        if extra:
            raise ParameterError(f"{str(path)!r}: unknown key(s) in [path]: {', '.join(sorted(extra))}; a 'planes' path takes theta, alpha, L")
        overrides.update({k: v for k, v in path_table.items() if k != "kind"})
    return base.replace(**overrides)


DEM_KEYS = {"kind", "dem", "release", "start", "polyline", "spacing", "smooth", "curvature", "runup_length", "runup_height", "toe"}


def dem_path_from_table(case_file: FsPath | None, table: dict) -> tuple[DemPath, dict]:
    """A ``[path]`` table of kind ``dem``: ``dem`` (a raster), and ``release`` (a thickness
    raster on the same grid) or ``start = [E, N]``; optional ``polyline`` (a CSV of ``E,N``),
    ``spacing`` [m] (default twice the cell size, never finer than it), ``smooth`` (points
    of the moving average, default 5), ``curvature`` (default true), ``runup_length`` and
    ``runup_height`` [m] (how far the traced path goes on up the opposite side, default 5000
    and 300), ``toe`` [m].  Returns the path and the block parameters a release raster gives
    (``H``, ``Omega``, ``l``)."""
    from . import terrain

    where = f"{str(case_file)!r} [path]" if case_file else "[path]"
    extra = set(table) - DEM_KEYS
    if extra:
        raise ParameterError(f"{where}: unknown key(s) {', '.join(sorted(extra))}; a 'dem' path takes {', '.join(sorted(DEM_KEYS - {'kind'}))}")
    root = case_file.parent if case_file else FsPath(".")

    def file_of(key):
        v = table.get(key)
        if v is None:
            return None
        if not isinstance(v, str):
            raise ParameterError(f"{where}: {key} must be a file name; got {v!r}")
        return (root / v).resolve()

    def number(key, default, lo=None):
        v = table.get(key, default)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or (lo is not None and v < lo):
            raise ParameterError(f"{where}: {key} must be a finite number{'' if lo is None else f' >= {lo:g}'}; got {v!r}")
        return float(v)

    if file_of("dem") is None:
        raise ParameterError(f"{where}: dem (a raster file) is required")
    dem = terrain.read_grid(file_of("dem"), "DEM")
    release = terrain.read_grid(file_of("release"), "release raster") if file_of("release") else None
    if release is not None and not release.same_grid(dem):
        raise ParameterError(f"{release.source} is on another grid than {dem.source}: shape {release.values.shape} against {dem.values.shape}, "
                             f"origin ({release.x0:g}, {release.y0:g}) against ({dem.x0:g}, {dem.y0:g}), cell {release.dx:g} against {dem.dx:g} m")
    curvature = table.get("curvature", True)
    if not isinstance(curvature, bool):
        raise ParameterError(f"{where}: curvature must be true or false; got {curvature!r}")
    spacing = number("spacing", 2.0 * dem.cell, 0.0)
    smooth = int(number("smooth", 5, 1))
    if file_of("polyline") is not None:
        from .io import read_polyline

        E, N = read_polyline(file_of("polyline"))
    else:
        st = table.get("start")
        if st is not None:
            if not (isinstance(st, list) and len(st) == 2 and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in st)):
                raise ParameterError(f"{where}: start must be [E, N] in m; got {st!r}")
            E0, N0 = float(st[0]), float(st[1])
        elif release is not None:
            t = np.nan_to_num(release.values, nan=0.0)
            Ec, Nc = release.centres()
            if not (t > 0).any():
                raise ParameterError(f"{release.source}: no cell with a positive thickness")
            E0, N0 = float((Ec * t).sum() / t.sum()), float((Nc * t).sum() / t.sum())
        else:
            raise ParameterError(f"{where}: give release (a thickness raster), start = [E, N] or polyline")
        E, N = terrain.trace(dem, E0, N0, release, number("runup_length", 5000.0, 0.0), number("runup_height", 300.0, 0.0))
    tr = terrain.transect(dem, E, N, spacing, smooth)
    prof = Profile.from_points(tr.h, tr.z)
    block = {}
    if release is not None:
        rb = terrain.release_block(release, dem, tr, lambda h: np.interp(h, prof.h, prof.s))
        block = {"H": rb.H, "Omega": rb.Omega, "l": rb.l}
        start = rb.start
    else:
        start = None
    if start is None:
        st = table.get("start")
        start = 0.0 if not isinstance(st, (int, float)) else float(st)
    toe = table.get("toe")
    path = DemPath(tuple(tr.h), tuple(tr.z), float(start), curvature, None if toe is None else number("toe", 0.0), str(file_of("dem")),
                   E=tuple(tr.E), N=tuple(tr.N), dem=str(file_of("dem")), release=str(file_of("release") or ""),
                   crs=None if dem.crs is None else dem.crs.to_string())
    return path, block


def _profile_path(case_file: FsPath, table: dict) -> ProfilePath:
    """A ``[path]`` table of kind ``profile``: ``profile`` (a CSV file, relative to the case
    file), ``start`` [m], optional ``curvature`` (default true) and ``toe`` [m]."""
    from .io import read_profile_csv

    where = f"{str(case_file)!r} [path]"
    extra = set(table) - {"kind", "profile", "start", "curvature", "toe"}
    if extra:
        raise ParameterError(f"{where}: unknown key(s) {', '.join(sorted(extra))}; a 'profile' path takes profile, start, curvature, toe")
    if not isinstance(table.get("profile"), str):
        raise ParameterError(f"{where}: profile must be the name of a CSV file with the header x,z")
    for key in ("start", "toe"):
        v = table.get(key)
        if key == "start" and v is None:
            raise ParameterError(f"{where}: start is required: the path coordinate (arc length from the first point) of the initial centroid [m]")
        if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)):
            raise ParameterError(f"{where}: {key} must be a finite number in m; got {v!r}")
    curvature = table.get("curvature", True)
    if not isinstance(curvature, bool):
        raise ParameterError(f"{where}: curvature must be true or false; got {curvature!r}")
    csv_path = (case_file.parent / table["profile"]).resolve()
    x, z = read_profile_csv(csv_path)
    toe = table.get("toe")
    return ProfilePath(tuple(x), tuple(z), float(table["start"]), curvature, None if toe is None else float(toe), str(csv_path))


def resolve(case_or_scenario: Any = DEFAULT_CASE, overrides: Mapping[str, Any] | None = None) -> Scenario:
    """A :class:`Scenario` from a case name, a TOML path, a Scenario, a :class:`Params` (on
    the default two planes) or a flat mapping, plus flat overrides."""
    if isinstance(case_or_scenario, Scenario):
        base = case_or_scenario
    elif isinstance(case_or_scenario, Params):
        base = Scenario(Planes(), case_or_scenario)
    elif isinstance(case_or_scenario, str):
        if case_or_scenario.endswith(".toml"):
            return load_toml(case_or_scenario, overrides)
        elif case_or_scenario not in CASES and FsPath(case_or_scenario).exists():
            raise ParameterError(f"{case_or_scenario!r} is a file or folder, not a case: case files are TOML and end in .toml; built-in cases: {', '.join(CASES)}")
        else:
            base = get_case(case_or_scenario).scenario()
    elif isinstance(case_or_scenario, Mapping):
        base = Scenario.from_values(case_or_scenario)
    elif case_or_scenario is None:
        base = get_case(DEFAULT_CASE).scenario()
    else:
        raise ParameterError(f"expected a case name, a .toml path, a Scenario, Params or a mapping; got {type(case_or_scenario).__name__}")
    return base.replace(**dict(overrides)) if overrides else base
