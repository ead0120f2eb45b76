"""The built-in cases (``data/cases.toml``, every value with its origin): the catalogue of
named scenarios that case files and the commands start from.

It imports no reader of case files: :mod:`runout.casefile` builds on it, and
:mod:`runout.cases` hands both on with :func:`runout.cases.resolve`.
"""

from __future__ import annotations

import functools
import tomllib
from dataclasses import dataclass, field
from pathlib import Path as FsPath
from typing import Any

from .params import ParameterError, Params
from .scenario import Scenario

DATA = FsPath(__file__).resolve().parent / "data"
CASES_FILE = DATA / "cases.toml"


@dataclass(frozen=True)
class Case:
    """A built-in case.

    Parameters
    ----------
    name, description : str
        Its name (``runout cases``) and what it is.
    values : dict
        Parameter -> ``(value, origin)`` in user units (value ``None``: from the path; the
        two planes' ``theta`` [deg], ``alpha`` [deg], ``L`` [m] among them).
    observed : dict
        Output -> ``(value, origin)``: what was observed, in the outputs' units (a list of
        values for a quantity per bin, e.g. the along-path balance of a DEM case).
    path_table : dict or None
        Its ``[path]`` table where it does not run on two planes.
    """

    name: str
    description: str
    values: dict[str, tuple[Any, str]]
    observed: dict[str, tuple[float, str]] = field(default_factory=dict)
    path_table: dict | None = None

    def scenario(self) -> Scenario:
        """The case's scenario (built once per process).

        Returns
        -------
        Scenario
            Its path and parameters.
        """
        return _scenario(self.name)


@functools.lru_cache(maxsize=None)
def _scenario(name: str) -> Scenario:
    """A built-in case's scenario (a DEM path traced once per process)."""
    from .paths import from_table, parametric_kind, zones_of

    case = CASES[name]
    given = {k: v for k, (v, _) in case.values.items() if v is not None}
    if case.path_table is None:
        return Scenario.from_values(given)
    base = Scenario(parametric_kind()(), Params())
    path, block = from_table(case.path_table, f"case {name!r} [path]", DATA, base.path)
    return Scenario(path, Params.from_mapping({**given, **block}), zones_of(path))  # the zones of its erodible depth, if any


def _load_cases(path: FsPath) -> tuple[dict[str, Case], str]:
    with open(path, "rb") as fh:
        data = tomllib.load(fh)
    default = data.pop("default")
    cases = {}
    for name, c in data.items():
        values = {k: (v.get("value"), v["origin"]) for k, v in c["values"].items()}
        observed = {k: (v["value"], v["origin"]) for k, v in c.get("observed", {}).items()}
        cases[name] = Case(name, c["description"], values, observed, c.get("path"))
    if default not in cases:
        raise RuntimeError(f"{path}: default case {default!r} is not defined")
    return cases, default


CASES, DEFAULT_CASE = _load_cases(CASES_FILE)


def get_case(name: str) -> Case:
    """The built-in case ``name``.

    Parameters
    ----------
    name : str
        A case name (``runout cases``).

    Returns
    -------
    Case
        The case.

    Raises
    ------
    runout.params.ParameterError
        For an unknown name, naming the built-in cases.
    """
    try:
        return CASES[name]
    except KeyError:
        raise ParameterError(f"unknown case {name!r}; built-in cases: {', '.join(CASES)}") from None
