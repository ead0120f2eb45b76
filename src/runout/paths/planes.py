"""The paper's two planes (Fig. 1) as a path kind."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..geometry import Profile, planes
from ..params import PLANES_PARAMETERS, check_planes
from .protocol import NoFiles
from .tables import check_keys


@dataclass(frozen=True)
class Planes(NoFiles):
    """A path of the paper's two planes (Fig. 1), in user units.

    Slope 1 at ``theta`` descends to the toe, slope 2 at ``alpha`` lies beyond it, the
    initial centroid ``L`` up slope 1 from the toe.  Validated on construction
    (:func:`runout.params.check_planes`).

    Parameters
    ----------
    theta : float, optional
        Slope of plane 1 [deg], positive descending.
    alpha : float, optional
        Slope of plane 2 [deg]: > 0 rises, < 0 descends.
    L : float, optional
        Path distance from the initial centroid to the toe, along slope 1 [m].

    Raises
    ------
    runout.params.ParameterError
        A value outside its range (``runout params``).
    """

    theta: float = PLANES_PARAMETERS["theta"].default
    alpha: float = PLANES_PARAMETERS["alpha"].default
    L: float = PLANES_PARAMETERS["L"].default
    kind = "planes"
    KEYS = tuple(PLANES_PARAMETERS)
    parameters = tuple(PLANES_PARAMETERS)

    def __post_init__(self):
        v = check_planes(self.values(), 0.0)
        for k, x in v.items():
            object.__setattr__(self, k, x)

    @classmethod
    def from_table(cls, table: dict, where: str, root, base) -> tuple["Planes", dict]:
        """Two planes from a ``[path]`` table of ``theta``, ``alpha`` [deg] and ``L`` [m].

        Those missing are the base case's (on two planes) or the defaults.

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
        path : Planes
            The path.
        block : dict
            ``{}``: two planes give no block parameters.

        Raises
        ------
        runout.params.ParameterError
            An unknown key or a value out of range.
        """
        check_keys(table, cls.KEYS, where, cls.kind)
        return (base.with_values(**table) if isinstance(base, cls) else cls(**table)), {}

    def amend(self, table: dict, where: str) -> "Planes":
        """This path changed by a ``[path]`` table without ``kind`` (new angles or distance).

        Parameters
        ----------
        table : dict
            The ``[path]`` table of a case file whose base case runs on this path.
        where : str
            Where the table stands, for messages.

        Returns
        -------
        Planes
            The changed path.

        Raises
        ------
        runout.params.ParameterError
            A key it does not take, or a bad value.
        """
        check_keys(table, self.KEYS, where, self.kind)
        return self.with_values(**table)

    def values(self) -> dict[str, float]:
        """Its parameters and their values (``theta`` [deg], ``alpha`` [deg], ``L`` [m]).

        Returns
        -------
        dict of str to float
            Name to value in user units.
        """
        return {"theta": self.theta, "alpha": self.alpha, "L": self.L}

    def with_values(self, **changes) -> "Planes":
        """A copy with some of its parameters changed (``theta``, ``alpha`` [deg], ``L`` [m]).

        Parameters
        ----------
        **changes : float
            Parameters in user units.

        Returns
        -------
        Planes
            The changed path.

        Raises
        ------
        runout.params.ParameterError
            A parameter it does not carry, or a value out of range.
        """
        return replace(self, **changes)

    def profile(self, l: float) -> Profile:
        """The two planes as a :class:`runout.geometry.Profile` (angles converted here, once).

        Parameters
        ----------
        l : float
            The block length [m].

        Returns
        -------
        runout.geometry.Profile
            The path by arc length [m] (:func:`runout.geometry.planes`).
        """
        return planes(math.radians(self.theta), math.radians(self.alpha), self.L, l)

    def check(self, l: float) -> None:
        """Refuse a block that does not lie on the path at the start (the rules across ``theta``, ``alpha``, ``L`` and ``l``, :func:`runout.params.check_planes`).

        Parameters
        ----------
        l : float
            The block length [m].

        Raises
        ------
        runout.params.ParameterError
            One line naming the fault and the allowed range.
        """
        check_planes(self.values(), l)

    def table(self) -> dict:
        """The ``[path]`` table that builds this path again (``inputs.toml``).

        Returns
        -------
        dict
            Its ``kind`` and keys as resolved (``theta``, ``alpha`` [deg], ``L`` [m]).
        """
        return {"kind": self.kind, **self.values()}

    @staticmethod
    def profiles_from_columns(cols: dict) -> tuple[list[Profile], np.ndarray]:
        """The distinct two-plane profiles of members given by columns, and each member's profile.

        Parameters
        ----------
        cols : dict
            Columns ``theta``, ``alpha`` [deg] and ``L`` [m] (validated, user units), one entry per member.

        Returns
        -------
        profiles : list of runout.geometry.Profile
            The distinct profiles.
        index : ndarray of int64
            The index of each member's profile.
        """
        g = np.stack([cols["theta"], cols["alpha"], cols["L"]], axis=1)
        uniq, inverse = np.unique(g, axis=0, return_inverse=True)
        return [Planes(*map(float, row)).profile(0.0) for row in uniq], inverse.reshape(-1).astype(np.int64)
