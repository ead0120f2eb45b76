"""The cases a run can start from: the built-in ones (:mod:`runout.builtin_cases`, handed
on here) and :func:`resolve`, which turns a case name, a case file, a :class:`Scenario`,
:class:`Params` or a mapping into a :class:`Scenario`.

The case-file reader is :mod:`runout.casefile`; the paths are :mod:`runout.paths`.
"""

from __future__ import annotations

from pathlib import Path as FsPath
from typing import Any, Mapping

from .builtin_cases import CASES, CASES_FILE, DATA, DEFAULT_CASE, Case, get_case  # noqa: F401  (the catalogue, reachable from here)
from .casefile import CASE_FILE, load_toml
from .params import ParameterError, Params
from .paths import DemPath, Planes, ProfilePath  # noqa: F401  (the path kinds, also reachable from here)
from .scenario import Scenario


def resolve(case_or_scenario: Any = DEFAULT_CASE, overrides: Mapping[str, Any] | None = None) -> Scenario:
    """The scenario of a case, with flat overrides.

    Parameters
    ----------
    case_or_scenario : str or Scenario or Params or mapping or None
        A built-in case name, a case file (a path ending in ``.toml``) or a case folder
        holding one (``case.toml``, written by ``runout site``), a :class:`Scenario`,
        a :class:`Params` (on the default two planes), a flat mapping of parameters (on the
        default path), or ``None`` for the default case.
    overrides : mapping, optional
        Flat parameter changes in user units (angles [deg], lengths [m]); on a case file
        they correct its values before they are checked.

    Returns
    -------
    Scenario
        The path and the parameters.

    Raises
    ------
    runout.params.ParameterError
        For an unknown case, a file that is not a case file, or a bad value.
    """
    if isinstance(case_or_scenario, Scenario):
        base = case_or_scenario
    elif isinstance(case_or_scenario, Params):
        base = Scenario(Planes(), case_or_scenario)
    elif isinstance(case_or_scenario, str):
        if not case_or_scenario.endswith(".toml") and (FsPath(case_or_scenario) / CASE_FILE).is_file():
            case_or_scenario = str(FsPath(case_or_scenario) / CASE_FILE)  # a case folder (runout site)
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
