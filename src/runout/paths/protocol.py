"""The path protocol: what every path kind gives, and what a path cut from a DEM tells a map.

:class:`PathKind` is the protocol, written as a :class:`typing.Protocol`: a kind need not
inherit from it (the built-in kinds do not), it only has to give its members.  Code
outside :mod:`runout.paths` asks a path through these members, never which kind it is.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path as FsPath
from typing import Any, ClassVar, Protocol, runtime_checkable


@runtime_checkable
class PathKind(Protocol):
    """What a mass runs on: one kind of path (two planes, a profile, a DEM transect, a plugin's).

    A kind is a class, usually a frozen dataclass, registered with
    :func:`runout.paths.register_kind`; its instances are the paths of
    :attr:`runout.scenario.Scenario.path`.  Angles are in degrees and lengths in metres
    (user units) in its values and tables; the :class:`runout.geometry.Profile` it gives is SI.

    Parameters
    ----------
    *args, **kwargs
        None: the protocol is not instantiated, its kinds are.

    Attributes
    ----------
    kind : str
        The name that a ``[path]`` table gives as ``kind``.
    KEYS : tuple of str
        The keys its ``[path]`` table takes (``kind`` aside); any other key is an error.
    parameters : tuple of str
        The parameters (:data:`runout.params.PLANES_PARAMETERS`) that it carries as values, which
        ``--set``, ensembles and calibration change like a material's (two planes: ``theta``
        [deg], ``alpha`` [deg], ``L`` [m]); ``()`` for a path given as data.  The batch runs
        members whose path has parameters on paths of their own, built from parameter
        columns (``profiles_from_columns`` of :func:`runout.paths.parametric_kind`).
    outputs : tuple of str
        The names of the files it adds to ``runout run --out`` (``profile.csv``, ...).

    Notes
    -----
    Optional members, which a kind may leave out (ask for them through the functions named):

    ``DATA_KEY`` : str or None
        A key that makes a ``[path]`` table without ``kind`` one of this kind
        (``profile = "x.csv"``; :func:`runout.paths.from_table`).
    ``zones()`` -> tuple of :class:`runout.entrainment.Zone`
        The erodible zones its own data give (:func:`runout.paths.zones_of`; none without it).
    ``dem_cut()`` -> :class:`DemCut`
        The DEM it was cut from and how, which ``runout map`` routes its members on
        (:func:`runout.paths.dem_cut_of`; ``None`` without it).
    """

    kind: ClassVar[str]
    KEYS: ClassVar[tuple[str, ...]]
    parameters: ClassVar[tuple[str, ...]]
    outputs: ClassVar[tuple[str, ...]]

    @classmethod
    def from_table(cls, table: dict, where: str, root: FsPath, base: "PathKind") -> tuple["PathKind", dict]:
        """The path of a ``[path]`` table, with the block parameters it gives itself.

        Parameters
        ----------
        table : dict
            The ``[path]`` table, without ``kind``.
        where : str
            Where the table stands, for messages.
        root : pathlib.Path
            The folder that relative file names in the table start from.
        base : PathKind
            The base case's path (a table may take values from it).

        Returns
        -------
        path : PathKind
            The path.
        block : dict
            The block parameters the path gives (a release raster: ``H`` [m], ``Omega``
            [m^2], ``l`` [m]), else ``{}``.
        """

    def amend(self, table: dict, where: str) -> "PathKind":
        """This path changed by a ``[path]`` table without ``kind``.

        Two planes take new angles, a profile the centripetal switch; a key it does not
        take is an error.

        Parameters
        ----------
        table : dict
            The ``[path]`` table of a case file whose base case runs on this path.
        where : str
            Where the table stands, for messages.

        Returns
        -------
        PathKind
            The changed path.
        """

    def values(self) -> dict[str, float]:
        """Its parameters (:attr:`parameters`) and their values.

        Returns
        -------
        dict
            Name -> value in user units (angles [deg], lengths [m]); ``{}`` for a path given
            as data.
        """

    def with_values(self, **changes: float) -> "PathKind":
        """A copy with some of its parameters changed.

        Parameters
        ----------
        **changes : float
            Parameters of :attr:`parameters` in user units ([deg], [m]); another is refused.

        Returns
        -------
        PathKind
            The changed path.
        """

    def profile(self, l: float) -> Any:
        """The profile a run sees.

        Parameters
        ----------
        l : float
            The block length [m].

        Returns
        -------
        runout.geometry.Profile
            The path as a polyline by arc length [m], the initial centroid at its ``start``.
        """

    def check(self, l: float) -> None:
        """Refuse a block that does not lie on the path at the start.

        Parameters
        ----------
        l : float
            The block length [m].

        Raises
        ------
        runout.params.ParameterError
            One line naming the fault and the allowed range.
        """

    def table(self) -> dict:
        """The ``[path]`` table that builds this path again (``inputs.toml``).

        Returns
        -------
        dict
            Its ``kind``, and the keys of :attr:`KEYS` as resolved (defaults applied, file
            names absolute).
        """

    def files(self) -> list[str]:
        """The input files it was read from (their SHA-256 go into ``provenance.json``).

        Returns
        -------
        list of str
            Absolute file names; ``[]`` for a path given by values.
        """

    def write_outputs(self, results: Any, out: FsPath, title: str) -> list:
        """Write the files of :attr:`outputs` into ``out`` (``runout run --out``).

        Parameters
        ----------
        results : sequence of runout.solver.Result
            The runs on this path.
        out : pathlib.Path
            The output folder.
        title : str
            The figures' title.

        Returns
        -------
        list of pathlib.Path
            The files written.
        """


class NoFiles:
    """The protocol's file members for a path kind that reads no file and adds none to ``runout run --out``.

    Two planes and a given profile inherit them; a kind of data files (a profile, a DEM
    transect) gives its own.

    Attributes
    ----------
    outputs : tuple of str
        ``()``: no files of its own in ``runout run --out``.
    """

    outputs: ClassVar[tuple[str, ...]] = ()

    def files(self) -> list[str]:
        """The input files it was read from: none (it is given by values or in memory).

        Returns
        -------
        list of str
            ``[]``.
        """
        return []

    def write_outputs(self, results: Any, out: FsPath, title: str) -> list:
        """Write its own files of ``runout run --out``: none.

        Parameters
        ----------
        results : sequence of runout.solver.Result
            The runs on this path.
        out : pathlib.Path
            The output folder.
        title : str
            The figures' title.

        Returns
        -------
        list of pathlib.Path
            ``[]``.
        """
        return []


@dataclass(frozen=True)
class DemCut:
    """How a path was cut from a DEM (:meth:`runout.paths.DemPath.dem_cut`).

    What ``runout map`` needs to route members over the same terrain, and to resample and
    smooth their paths as this one was.

    Parameters
    ----------
    dem : str
        The DEM file (absolute).
    release : str
        The release-thickness raster on the DEM's grid, ``""`` for none.
    erodible_depth : str
        The erodible-depth raster [m] on the DEM's grid, ``""`` for none.
    erodible_saturated : bool
        Whether the erodible material is saturated.
    spacing : float
        The resampling of the path [m].
    smooth, smooth_z : int
        The points (odd) of the moving averages of the plan path and of the elevations.
    runup : tuple of float
        ``(runup_length, runup_height)`` [m]: how far a traced path goes on up the opposite side.
    curvature : bool
        The centripetal load at bends on or off.
    bend_width : float
        The window over which each vertex's turning is spread [m].
    E, N : tuple of float
        The plan coordinates of the path's vertices [m] (the DEM's CRS).
    crs : str or None
        The DEM's CRS, ``None`` when it has none.
    built_from : tuple of (str, object)
        The ``[path]`` table the path was built from, as sorted pairs, file names absolute.
    """

    dem: str
    release: str
    erodible_depth: str
    erodible_saturated: bool
    spacing: float
    smooth: int
    smooth_z: int
    runup: tuple
    curvature: bool
    bend_width: float
    E: tuple
    N: tuple
    crs: str | None
    built_from: tuple


def members(protocol: type = PathKind) -> tuple[str, ...]:
    """The members a path kind must give: those the protocol declares.

    Parameters
    ----------
    protocol : type
        A :class:`typing.Protocol` class.

    Returns
    -------
    tuple of str
        Its attributes and methods, in the order declared.
    """
    names = list(getattr(protocol, "__annotations__", {})) + [n for n, v in vars(protocol).items() if callable(v) or isinstance(v, classmethod)]
    return tuple(dict.fromkeys(n for n in names if not n.startswith("_")))
