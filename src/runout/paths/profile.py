"""A terrain profile given as data (a CSV of ``x, z``) as a path kind; and :class:`Given`, a
:class:`runout.geometry.Profile` handed over as it is."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path as FsPath

import numpy as np

from ..geometry import Profile
from ..params import ParameterError
from .protocol import NoFiles
from .tables import BEND_WIDTH, bend_width_of, check_keys, curvature_of, erodible_saturated_of


class _DataPath:
    """A path given as data: it carries no parameters (``values`` is empty)."""

    parameters = ()

    def values(self) -> dict:
        return {}

    def with_values(self, **changes):
        if changes:  # runout.scenario.Scenario.replace names the kinds they belong to
            raise ParameterError(f"parameters {', '.join(map(repr, changes))} are not parameters of a {self.kind!r} path: it carries none")
        return self


@dataclass(frozen=True)
class ProfilePath(_DataPath):
    """A path given as a terrain profile: points ``(x, z)``, horizontal distance and elevation.

    The erodible depth at the points, if given, makes the path's erodible zones (:meth:`zones`).

    Parameters
    ----------
    x : tuple of float
        Horizontal distance of the points [m], strictly increasing.
    z : tuple of float
        Elevation of the points [m].
    start : float
        Path coordinate of the initial centroid [m] (arc length from the first point).
    curvature : bool, optional
        The centripetal load at bends on (default) or off.
    toe : float, optional
        Path coordinate where ``front_beyond_toe_m`` is measured [m]; default the lowest point.
    source : str, optional
        The CSV file it was read from.
    bend_width : float, optional
        Window over which each vertex's turning is spread [m] (:data:`runout.paths.BEND_WIDTH`).
    depth : tuple of float, optional
        Erodible depth at each point [m] (empty: none).
    erodible_saturated : bool, optional
        Whether the erodible material is saturated.
    """

    x: tuple
    z: tuple
    start: float
    curvature: bool = True
    toe: float | None = None
    source: str = ""
    bend_width: float = BEND_WIDTH
    depth: tuple = ()
    erodible_saturated: bool = False
    kind = "profile"
    DATA_KEY = "profile"  # a [path] table without kind but with this key is a profile
    KEYS = ("profile", "start", "curvature", "bend_width", "toe", "erodible_saturated")
    outputs = ("profile.csv", "profile.png")

    @classmethod
    def from_table(cls, table: dict, where: str, root: FsPath, base) -> tuple["ProfilePath", dict]:
        """A profile from a ``[path]`` table of kind ``profile``.

        Its keys: ``profile`` (a CSV file with the header ``x,z``, or ``x,z,erodible_depth``,
        relative to the case file), ``start`` [m], optional ``curvature`` (default true),
        ``bend_width`` [m], ``toe`` [m] and ``erodible_saturated`` (with the depth column;
        default false).

        Parameters
        ----------
        table : dict
            The ``[path]`` table, without ``kind``.
        where : str
            Where the table stands, for messages.
        root : path
            The folder that relative file names start from (the case file's).
        base : object
            The base case's path.

        Returns
        -------
        path : ProfilePath
            The path.
        block : dict
            ``{}``: a profile gives no block parameters.

        Raises
        ------
        runout.params.ParameterError
            An unknown or missing key, a bad value, or a bad CSV file (the message names it).
        """
        from ..io import read_profile_csv

        check_keys(table, cls.KEYS, where, cls.kind)
        if not isinstance(table.get("profile"), str):
            raise ParameterError(f"{where}: profile must be the name of a CSV file with the header x,z")
        for key in ("start", "toe"):
            v = table.get(key)
            if key == "start" and v is None:
                raise ParameterError(f"{where}: start is required: the path coordinate (arc length from the first point) of the initial centroid [m]")
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)):
                raise ParameterError(f"{where}: {key} must be a finite number in m; got {v!r}")
        csv_path = (FsPath(root) / table["profile"]).resolve()
        x, z, depth = read_profile_csv(csv_path)
        toe = table.get("toe")
        return cls(tuple(x), tuple(z), float(table["start"]), curvature_of(table, where), None if toe is None else float(toe), str(csv_path),
                   bend_width_of(table, where), () if depth is None else tuple(depth),
                   erodible_saturated_of(table, where, depth is not None)), {}

    def zones(self) -> tuple:
        """The erodible zones of the depth at the points (:func:`runout.entrainment.zones_from_depth`).

        Returns
        -------
        tuple of runout.entrainment.Zone
            The zones; none without a depth.
        """
        if not self.depth:
            return ()
        from ..entrainment import zones_from_depth

        return zones_from_depth(self.x, self.z, self.depth, self.erodible_saturated, self.depth_source)

    @property
    def depth_source(self) -> str:
        """What the erodible depth came from (messages): the profile's file."""
        return f"{self.kind} {self.source}".strip()

    def amend(self, table: dict, where: str) -> "ProfilePath":
        """This path changed by a ``[path]`` table without ``kind`` (the only keys it takes are ``curvature`` and ``bend_width`` [m]).

        Parameters
        ----------
        table : dict
            The ``[path]`` table of a case file whose base case runs on this path.
        where : str
            Where the table stands, for messages.

        Returns
        -------
        ProfilePath
            The changed path.

        Raises
        ------
        runout.params.ParameterError
            A key it does not take, or a bad value.
        """
        extra = set(table) - {"curvature", "bend_width"}
        if extra:
            raise ParameterError(f"{where}: {', '.join(sorted(extra))}: the base case's path is a {self.kind!r} path; a [path] table without "
                                 f"kind can only switch its curvature and bend_width; give kind and the whole path to replace it")
        return replace(self, curvature=curvature_of(table, where, self.curvature),
                       bend_width=bend_width_of(table, where) if "bend_width" in table else self.bend_width)

    def profile(self, l: float) -> Profile:
        """The profile a run sees (bounded: the run ends at the profile's ends).

        Parameters
        ----------
        l : float
            The block length [m].

        Returns
        -------
        runout.geometry.Profile
            The path by arc length [m], the initial centroid at its ``start``.
        """
        return Profile.from_points(np.array(self.x), np.array(self.z), toe=self.toe, start=self.start,
                                   description=f"{self.kind} {self.source}" if self.source else self.kind, curvature=self.curvature, bounded=True,
                                   bend_width=self.bend_width)

    def check(self, l: float) -> None:
        """Refuse a block that does not lie on the path at the start (the block no longer than the profile, ``start`` within ``[l/2, s_end - l/2]``, the toe on the profile).

        Parameters
        ----------
        l : float
            The block length [m].

        Raises
        ------
        runout.params.ParameterError
            One line naming the fault and the allowed range.
        """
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

    def table(self) -> dict:
        """The ``[path]`` table that builds this path again (``inputs.toml``).

        Returns
        -------
        dict
            Its ``kind`` and keys as resolved (``profile`` absolute, ``start``, ``curvature``, ``bend_width``, ``toe``).
        """
        t = {"kind": self.kind, "profile": self.source, "start": self.start, "curvature": self.curvature, "bend_width": self.bend_width}
        if self.toe is not None:
            t["toe"] = self.toe
        if self.depth:
            t["erodible_saturated"] = self.erodible_saturated
        return t

    def files(self) -> list[str]:
        """The input files it was read from (their SHA-256 go into ``provenance.json``).

        Returns
        -------
        list of str
            Absolute file names (the CSV file).
        """
        return [self.source] if self.source else []

    def write_outputs(self, results, out: FsPath, title: str) -> list[FsPath]:
        """Write its own files of ``runout run --out`` (``profile.csv``, readable as a case's profile, with its erodible depth if it has one, and ``profile.png``).

        Parameters
        ----------
        results : sequence of runout.solver.Result
            The runs on this path.
        out : path
            The output folder.
        title : str
            The figures' title.

        Returns
        -------
        list of pathlib.Path
            The files written.
        """
        from .. import io, plots

        prof = results[0].scenario.profile()
        return [io.write_profile_csv(prof, FsPath(out) / "profile.csv", self.depth or None), plots.plot_profile(results, prof, FsPath(out) / "profile.png", title)]


@dataclass(frozen=True, eq=False)
class Given(NoFiles, _DataPath):
    """A :class:`runout.geometry.Profile` as it is; not a ``[path]`` kind.

    The batch hands a member over to the single-run engine on its own profile.

    Parameters
    ----------
    prof : runout.geometry.Profile
        The profile.
    """

    prof: Profile
    kind = "given"
    KEYS = ()
    NO_TABLE = "a given profile has no [path] table; write it with runout.io.write_profile_csv and use kind = \"profile\""

    @classmethod
    def from_table(cls, table: dict, where: str, root, base):
        """Refused: a given profile is built from a :class:`runout.geometry.Profile`, not from a table.

        Parameters
        ----------
        table : dict
            A ``[path]`` table.
        where : str
            Where it stands, for the message.
        root : pathlib.Path
            The folder of relative file names (unused).
        base : PathKind
            The base case's path (unused).

        Raises
        ------
        runout.params.ParameterError
            Always, saying how to give the profile as a table.
        """
        raise ParameterError(f"{where}: {cls.NO_TABLE}")

    def amend(self, table: dict, where: str):
        """Refused: a given profile takes no ``[path]`` table.

        Parameters
        ----------
        table : dict
            A ``[path]`` table without ``kind``.
        where : str
            Where it stands, for the message.

        Raises
        ------
        runout.params.ParameterError
            Always, saying how to give the profile as a table.
        """
        raise ParameterError(f"{where}: {self.NO_TABLE}")

    def profile(self, l: float) -> Profile:
        """The profile a run sees (the profile given).

        Parameters
        ----------
        l : float
            The block length [m].

        Returns
        -------
        runout.geometry.Profile
            The path by arc length [m], the initial centroid at its ``start``.
        """
        return self.prof

    def check(self, l: float) -> None:
        """Refuse a block that does not lie on the path at the start (nothing is checked: the profile was built for the block).

        Parameters
        ----------
        l : float
            The block length [m].

        Raises
        ------
        runout.params.ParameterError
            One line naming the fault and the allowed range.
        """
        return None

    def table(self) -> dict:
        """A given profile has no ``[path]`` table.

        Raises
        ------
        runout.params.ParameterError
            Always (write the profile with :func:`runout.io.write_profile_csv` and use kind ``profile``).
        """
        raise ParameterError(self.NO_TABLE)
