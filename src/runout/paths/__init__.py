"""Path kinds: the one registry of what a mass can run on.

A ``[path]`` table of a case file names its ``kind``; :data:`KINDS` maps each kind to the
class that implements it.  Adding a kind is one module with one class that follows the
protocol, :class:`PathKind` (:mod:`runout.paths.protocol`), registered with
:func:`register_kind` (a plugin does so from an entry point of the group ``runout.paths``,
see :func:`load_plugins`).  No code outside this package asks which kind a path is: it
asks the path, through the protocol's members and the functions here
(:func:`from_table`, :func:`parameters_of`, :func:`zones_of`, :func:`dem_cut_of`).

The kinds' modules import nothing from this one: the keys they share are read in
:mod:`runout.paths.tables`.
"""

from __future__ import annotations

from pathlib import Path as FsPath
from typing import Any, Mapping

from ..catalogue import CATALOGUE
from ..params import ParameterError
from .dem import DemPath
from .planes import Planes
from .profile import Given, ProfilePath
from .protocol import DemCut, NoFiles, PathKind, members
from .tables import BEND_WIDTH, bend_width_of, check_keys, curvature_of, erodible_saturated_of

KINDS: Mapping[str, type] = CATALOGUE.kinds  # read-only (the model catalogue); register_kind and unregister_kind change it
PLUGIN_GROUP = "runout.paths"


def register_kind(cls: type) -> type:
    """Add a path kind, a class that follows the protocol :class:`PathKind`; usable as a decorator.

    ``cls`` is the kind's class (its ``kind`` names it).

    Returns
    -------
    type
        ``cls``.

    Raises
    ------
    TypeError
        A member of the protocol is missing.
    ValueError
        The kind is registered already.
    """
    missing = [a for a in members(PathKind) if not hasattr(cls, a)]
    if missing:
        raise TypeError(f"path kind {getattr(cls, 'kind', cls.__name__)!r} lacks {', '.join(missing)} (runout.paths protocol)")
    CATALOGUE.add_kind(cls)
    return cls


def _register_plugin_class(cls: type) -> None:
    """An entry point that names a path kind's class: registered unless a class of that name is."""
    if cls.__name__ not in {k.__name__ for k in KINDS.values()}:
        register_kind(cls)


CATALOGUE.on_class(PLUGIN_GROUP, _register_plugin_class)


def unregister_kind(kind: str) -> None:
    """Remove a path kind (tests).

    Parameters
    ----------
    kind : str
        The kind's name.
    """
    CATALOGUE.remove_kind(kind)


def load_plugins(rescan: bool = False) -> dict[str, str]:
    """The plugins of the group ``runout.paths``, loaded once by the catalogue's one loader.

    An entry point names a path kind's class (registered) or a callable (called); the loader
    (:meth:`runout.catalogue.Catalogue.load`) loads the rheology plugins too, on the first
    look-up in any table of the catalogue, so this call is never needed first.  One that
    fails is reported on stderr and skipped.

    Parameters
    ----------
    rescan : bool, optional
        Scan the entry points again.

    Returns
    -------
    dict of str to str
        Entry point name to ``"loaded"`` or the error.
    """
    return CATALOGUE.plugins(PLUGIN_GROUP, rescan)


def get_kind(kind: Any, where: str = "[path]") -> type:
    """The class of a path kind.

    Parameters
    ----------
    kind : str
        The kind's name (a ``[path]`` table's ``kind``).
    where : str, optional
        Where it stands, for messages.

    Returns
    -------
    type
        The kind's class.

    Raises
    ------
    runout.params.ParameterError
        An unknown kind (the message names the known ones).
    """
    if not isinstance(kind, str) or kind not in KINDS:
        raise ParameterError(f"{where}: kind = {kind!r}; the known kinds: {', '.join(map(repr, KINDS))}")
    return KINDS[kind]


def _named_kind(table: Any, where: str) -> type | None:
    """The kind that a ``[path]`` table names: by its ``kind``, or by a kind's ``DATA_KEY``
    among its keys (``profile = "x.csv"``); ``None``: it amends the base case's path."""
    if not isinstance(table, dict):
        raise ParameterError(f"{where}: 'path' must be a table, [path]")
    if "kind" in table:
        return get_kind(table["kind"], where)
    for cls in KINDS.values():
        key = getattr(cls, "DATA_KEY", None)
        if key is not None and key in table:
            return cls
    return None


def from_table(table: Any, where: str, root: FsPath, base: PathKind) -> tuple[PathKind, dict]:
    """The path of a ``[path]`` table and the block parameters it gives.

    With ``kind``, that kind builds it (its ``from_table``); without, a table whose keys
    name a kind's ``DATA_KEY`` (``profile = "x.csv"``) is that kind, and any other table
    amends the base case's path (``base.amend``).

    Parameters
    ----------
    table : dict
        The ``[path]`` table.
    where : str
        Where the table stands, for messages.
    root : pathlib.Path
        The folder that relative file names start from.
    base : PathKind
        The base case's path.

    Returns
    -------
    path : PathKind
        The path.
    block : dict
        The block parameters it gives (``H`` [m], ``Omega`` [m^2], ``l`` [m] of a release
        raster), else ``{}``.
    """
    cls = _named_kind(table, where)
    if cls is None:
        return base.amend(table, where), {}
    return cls.from_table({k: v for k, v in table.items() if k != "kind"}, where, root, base)


def parameters_of(table: Any, where: str, base: PathKind) -> tuple[str, ...]:
    """The parameters that the path of a ``[path]`` table will carry, before it is built.

    ``--set`` corrects those in the table (the path as :func:`from_table` builds it).

    Parameters
    ----------
    table : dict
        The ``[path]`` table.
    where : str
        Where the table stands, for messages.
    base : PathKind
        The base case's path (a table without ``kind`` or data key amends it).

    Returns
    -------
    tuple of str
        The parameter names (``theta, alpha, L`` on two planes; ``()`` for a path of data).
    """
    cls = _named_kind(table, where)
    return tuple(base.parameters if cls is None else cls.parameters)


def parameter_owner(name: str) -> list[str]:
    """The kinds whose paths carry parameter ``name``.

    Parameters
    ----------
    name : str
        A parameter name.

    Returns
    -------
    list of str
        The names of the kinds whose ``parameters`` hold it.
    """
    return [k for k, cls in KINDS.items() if name in cls.parameters]


def parametric_kind() -> type:
    """The kind whose paths are built from parameter columns (two planes).

    For batch members that run on paths of their own.

    Returns
    -------
    type
        The one registered kind with ``parameters``.

    Raises
    ------
    RuntimeError
        Not exactly one such kind is registered.
    """
    kinds = [cls for cls in KINDS.values() if cls.parameters]
    if len(kinds) != 1:
        raise RuntimeError(f"expected one path kind with parameters; found {[c.kind for c in kinds]}")
    return kinds[0]


def zones_of(path: PathKind) -> tuple:
    """The erodible zones a path's own data give.

    Parameters
    ----------
    path : PathKind
        A path.

    Returns
    -------
    tuple of runout.entrainment.Zone
        Those of its optional ``zones()``, else ``()``.
    """
    fn = getattr(path, "zones", None)
    return tuple(fn()) if fn is not None else ()


def dem_cut_of(path: PathKind) -> DemCut | None:
    """How a path was cut from a DEM, for ``runout map``.

    Parameters
    ----------
    path : PathKind
        A path.

    Returns
    -------
    DemCut or None
        That of its optional ``dem_cut()``; ``None`` for a path not cut from a DEM.
    """
    fn = getattr(path, "dem_cut", None)
    return fn() if fn is not None else None


for _cls in (Planes, ProfilePath, DemPath):
    register_kind(_cls)

__all__ = ["KINDS", "PathKind", "NoFiles", "DemCut", "register_kind", "unregister_kind", "get_kind", "from_table", "parameters_of", "parameter_owner",
           "parametric_kind", "zones_of", "dem_cut_of", "check_keys", "curvature_of", "bend_width_of", "erodible_saturated_of", "BEND_WIDTH",
           "Planes", "ProfilePath", "DemPath", "Given", "load_plugins"]
