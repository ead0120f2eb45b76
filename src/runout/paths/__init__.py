"""Path kinds: the one registry of what a mass can run on.

A ``[path]`` table of a case file names its ``kind``; :data:`KINDS` maps each kind to the
class that implements it.  Adding a kind is one module with one class that follows the
protocol below, registered with :func:`register_kind` (a plugin does so from an entry
point of the group ``runout.paths``, see :func:`load_plugins`).  No code outside this
package asks which kind a path is: it asks the path.

The protocol
------------
A path kind is a frozen dataclass with

``kind`` : str (class attribute)
    The name a ``[path]`` table gives.
``KEYS`` : tuple of str (class attribute)
    The keys its ``[path]`` table takes (``kind`` aside); any other key is an error.
``parameters`` : tuple of str (class attribute)
    The parameters (:data:`runout.params.PLANES_SPECS`) that it carries as values, which
    ``--set``, ensembles and calibration may change like a material's (two planes:
    ``theta, alpha, L``); ``()`` for a path given as data.  The batch runs members whose
    path has parameters on a path of their own built from parameter columns
    (:meth:`profiles_from_columns`).
``from_table(table, where, root, base)`` : classmethod
    The path built from a ``[path]`` table (``where`` names it in messages, ``root`` is the
    folder relative file names start from, ``base`` the base case's path); returns
    ``(path, block)`` with the block parameters the path itself gives (``H, Omega, l`` of a
    release raster), else ``{}``.
``amend(table, where)``
    The path changed by a ``[path]`` table without ``kind`` (two planes: new angles; a
    profile: the centripetal switch); a key it does not take is an error.
``values()``, ``with_values(**changes)``
    Its parameters and their values (user units), and a copy with some changed.
``profile(l)``
    Its :class:`runout.geometry.Profile` for a block of length ``l`` [m].
``check(l)``
    Raise :class:`runout.params.ParameterError` unless a block of length ``l`` [m] lies on it
    at the start.
``table()``
    The ``[path]`` table that builds it again (``inputs.toml``; file names absolute).
``files()``
    The input files it was read from (their SHA-256 go into ``provenance.json``).
``outputs``, ``write_outputs(results, out, title)``
    The names of the files it adds to ``runout run --out`` (``profile.csv``, ``map.png``,
    ...) and the function that writes them; returns the paths written.

Optional:

``zones()``
    The erodible zones its own data give (:class:`runout.entrainment.Zone`: an erodible-depth
    column of a profile, a raster along a DEM transect); a kind without it gives none.
"""

from __future__ import annotations

import math

import sys
from pathlib import Path as FsPath
from typing import Any

from ..params import ParameterError

KINDS: dict[str, type] = {}
PLUGIN_GROUP = "runout.paths"
_PLUGINS: dict[str, str] = {}
_SCANNED = False


def register_kind(cls: type) -> type:
    """Add a path kind (a class that follows the protocol of this module); usable as a decorator."""
    missing = [a for a in ("kind", "KEYS", "parameters", "from_table", "amend", "values", "with_values", "profile", "check", "table", "files",
                           "outputs", "write_outputs") if not hasattr(cls, a)]
    if missing:
        raise TypeError(f"path kind {getattr(cls, 'kind', cls.__name__)!r} lacks {', '.join(missing)} (runout.paths protocol)")
    if cls.kind in KINDS:
        raise ValueError(f"path kind {cls.kind!r} registered twice")
    KINDS[cls.kind] = cls
    return cls


def unregister_kind(kind: str) -> None:
    """Remove a path kind (tests)."""
    KINDS.pop(kind)


def load_plugins(rescan: bool = False) -> dict[str, str]:
    """Load every entry point of the group ``runout.paths`` (scanned once per process; again
    with ``rescan``); one that fails is reported on stderr and skipped.  Returns entry point
    name -> ``loaded`` or the error."""
    global _SCANNED
    from importlib.metadata import entry_points

    if _SCANNED and not rescan:
        return _PLUGINS
    _SCANNED = True

    for ep in entry_points(group=PLUGIN_GROUP):
        if ep.name in _PLUGINS:
            continue
        try:
            obj = ep.load()
            if isinstance(obj, type) and obj.__name__ not in {k.__name__ for k in KINDS.values()}:
                register_kind(obj)
            elif callable(obj) and not isinstance(obj, type):
                obj()
            _PLUGINS[ep.name] = "loaded"
        except Exception as exc:  # a broken plugin must not break runout
            _PLUGINS[ep.name] = f"{type(exc).__name__}: {exc}"
            print(f"runout: warning: the path plugin {ep.name!r} ({ep.value}) failed to load: {_PLUGINS[ep.name]}", file=sys.stderr)
    return _PLUGINS


def get_kind(kind: Any, where: str = "[path]") -> type:
    """The class of path kind ``kind``; the error names the known kinds."""
    load_plugins()
    if not isinstance(kind, str) or kind not in KINDS:
        raise ParameterError(f"{where}: kind = {kind!r}; the known kinds: {', '.join(map(repr, KINDS))}")
    return KINDS[kind]


def from_table(table: Any, where: str, root: FsPath, base) -> tuple[Any, dict]:
    """The path of a ``[path]`` table and the block parameters it gives.

    With ``kind``, that kind builds it (:meth:`from_table`); without, a table whose keys
    name a file kind's data key (``profile = "x.csv"``) is that kind, and any other table
    amends the base case's path (``base.amend``)."""
    if not isinstance(table, dict):
        raise ParameterError(f"{where}: 'path' must be a table, [path]")
    if "kind" in table:
        return get_kind(table["kind"], where).from_table({k: v for k, v in table.items() if k != "kind"}, where, root, base)
    for cls in KINDS.values():
        key = getattr(cls, "DATA_KEY", None)
        if key is not None and key in table:
            return cls.from_table(table, where, root, base)
    return base.amend(table, where), {}


def parameter_owner(name: str) -> list[str]:
    """The kinds whose paths carry parameter ``name``."""
    return [k for k, cls in KINDS.items() if name in cls.parameters]


def parametric_kind() -> type:
    """The kind whose paths are built from parameter columns (two planes), for members that
    run on paths of their own."""
    kinds = [cls for cls in KINDS.values() if cls.parameters]
    if len(kinds) != 1:
        raise RuntimeError(f"expected one path kind with parameters; found {[c.kind for c in kinds]}")
    return kinds[0]


def check_keys(table: dict, keys, where: str, kind: str) -> None:
    """Refuse a key of ``table`` that the kind does not take, naming what it takes."""
    extra = set(table) - set(keys) - {"kind"}
    if extra:
        raise ParameterError(f"{where}: unknown key(s) {', '.join(sorted(extra))}; a {kind!r} path takes {', '.join(keys)}")


def curvature_of(table: dict, where: str, default: bool = True) -> bool:
    """The ``curvature`` switch of a ``[path]`` table (the centripetal load at bends)."""
    value = table.get("curvature", default)
    if not isinstance(value, bool):
        raise ParameterError(f"{where}: curvature must be true or false; got {value!r}")
    return value


def zones_of(path) -> tuple:
    """The erodible zones a path's own data give (its optional ``zones()``), else ``()``."""
    fn = getattr(path, "zones", None)
    return tuple(fn()) if fn is not None else ()


def erodible_saturated_of(table: dict, where: str, has_depth: bool) -> bool:
    """The ``erodible_saturated`` switch of a ``[path]`` table: whether the material an erodible
    depth gives is saturated (runout.entrainment; default false)."""
    value = table.get("erodible_saturated", False)
    if not isinstance(value, bool):
        raise ParameterError(f"{where}: erodible_saturated must be true or false; got {value!r}")
    if "erodible_saturated" in table and not has_depth:
        raise ParameterError(f"{where}: erodible_saturated is given but the path has no erodible depth (a profile's erodible_depth "
                             "column, a DEM case's erodible_depth raster)")
    return value


# The window over which the turning of a drawn path's vertices is spread (docs/paths.md, the
# centripetal load at bends): a profile or a DEM transect is read as samples of a smooth
# curve, so by default each vertex turns between the midpoints of its two segments.
BEND_WIDTH = math.inf


def bend_width_of(table: dict, where: str) -> float:
    """The ``bend_width`` of a ``[path]`` table [m]: the window over which the turning at each
    vertex is spread (at most to the midpoints of its segments), ``0`` for sharp vertices."""
    value = table.get("bend_width", BEND_WIDTH)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not value >= 0.0:
        raise ParameterError(f"{where}: bend_width = {value!r} must be a number in [0, inf] m (0: sharp vertices; inf, the default: "
                             f"to the midpoints of each vertex's two segments)")
    return float(value)


from .planes import Planes  # noqa: E402
from .profile import Given, ProfilePath  # noqa: E402
from .dem import DemPath  # noqa: E402

for _cls in (Planes, ProfilePath, DemPath):
    register_kind(_cls)

__all__ = ["KINDS", "register_kind", "unregister_kind", "get_kind", "from_table", "parameter_owner", "parametric_kind", "Planes", "ProfilePath",
           "DemPath", "Given", "load_plugins"]
