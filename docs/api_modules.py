"""The documented API of runout: which modules, and which of their objects, are public.

This list is the one definition of the API reference. ``docs/conf.py`` writes one page per
module from it, and ``tests/test_docstrings.py`` checks every object it names against
numpydoc's validation, so a page and its check cannot drift apart.

A module's public objects are the functions and classes *defined* in it (an object's
``__module__`` is the module) whose names do not start with ``_``; a class's public methods
and properties are those defined in the class body. Re-exports (``runout.simulate`` is
``runout.solver.simulate``) are documented once, in their home module; the top-level page
lists them with links.
"""

from __future__ import annotations

import importlib
import inspect

#: The modules of the API reference, in the order of its table of contents.
API_MODULES = (
    "runout",
    "runout.api",
    "runout.scenario",
    "runout.cases",
    "runout.builtin_cases",
    "runout.catalogue",
    "runout.params",
    "runout.rheology",
    "runout.physics",
    "runout.geometry",
    "runout.terrain",
    "runout.paths",
    "runout.paths.protocol",
    "runout.paths.tables",
    "runout.paths.planes",
    "runout.paths.profile",
    "runout.paths.dem",
    "runout.site",
    "runout.styles",
    "runout.solver",
    "runout.plan",
    "runout.outcome",
    "runout.balance",
    "runout.entrainment",
    "runout.batch",
    "runout.empirical",
    "runout.events",
    "runout.calibrate",
    "runout.io",
    "runout.provenance",
    "runout.runfolder",
    "runout.maps",
    "runout.maps.route",
    "runout.maps.outputs",
    "runout.maps.bins",
    "runout.maps.flowmap",
    "runout.distributions",
    "runout.ensemble",
    "runout.ensemble.spec",
    "runout.ensemble.sampling",
    "runout.ensemble.execute",
    "runout.ensemble.statistics",
    "runout.ensemble.sensitivity",
    "runout.inference",
    "runout.inference.priors",
    "runout.inference.backanalysis",
    "runout.inference.errors",
    "runout.inference.loo",
    "runout.inference.outputs",
    "runout.inference.workflow",
    "runout.flow",
    "runout.flow.basal",
    "runout.flow.case",
    "runout.flow.core",
    "runout.flow.mass",
    "runout.flow.solver",
    "runout.plots",
    "runout.plots.run",
    "runout.plots.ensemble",
    "runout.plots.inference",
    "runout.plots.maps",
    "runout.plots.balance",
    "runout.plots.reproduce",
    "runout.reproduce",
    "runout.reproduce.studies",
    "runout.reproduce.findings",
    "runout.reproduce.tables",
    "runout.reproduce.report",
)

#: The modules left out of the API reference, each with its reason. Every module of the
#: package is in one of the two lists (tests/test_docstrings.py checks it), so a new module
#: is a choice, not an omission.
INTERNAL_MODULES = {
    "runout.cli": "the command line; `runout --help` and the docs' pages document it",
    "runout.casefile": "reads case files for runout.cases.resolve; the format is in docs/cases.md and docs/paths.md",
    "runout.stepper": "the compiled batch stepper behind runout.batch (Numba); docs/batch.md",
    "runout.numerics": "the solvers' numerical settings, constants with their reasons; docs/numerics.md",
    "runout.progress": "the progress bar on stderr",
    "runout._jit": "private: the jitable decorator",
    "runout._dopri": "private: the Dormand-Prince tableau of the stepper",
}


def _defined_here(module, name: str, obj) -> bool:
    return (not name.startswith("_") and (inspect.isfunction(obj) or inspect.isclass(obj))
            and getattr(obj, "__module__", None) == module.__name__)


def _is_jit(obj) -> bool:
    """A Numba dispatcher stands for the Python function it compiles (``py_func``)."""
    return hasattr(obj, "py_func") and inspect.isfunction(obj.py_func)


def module_objects(modname: str) -> list[tuple[str, str]]:
    """The public functions and classes defined in a module, as (kind, name) pairs.

    Parameters
    ----------
    modname : str
        A module of :data:`API_MODULES`.

    Returns
    -------
    list of tuple of (str, str)
        ``("function", name)`` or ``("class", name)``, in the order of the module's namespace.
    """
    module = importlib.import_module(modname)
    found = []
    for name, obj in vars(module).items():
        target = obj.py_func if _is_jit(obj) else obj
        if _defined_here(module, name, target):
            found.append(("class" if inspect.isclass(target) else "function", name))
    return found


def class_members(cls) -> list[str]:
    """The public methods and properties defined in a class body (not inherited).

    Parameters
    ----------
    cls : type
        A class of the documented API.

    Returns
    -------
    list of str
        The member names, in the order of the class body.
    """
    import dataclasses

    fields = {f.name for f in dataclasses.fields(cls)} if dataclasses.is_dataclass(cls) else set()
    names = []
    for name, obj in vars(cls).items():
        if name.startswith("_") or name in fields:  # a field whose default is a function is not a method
            continue
        if isinstance(obj, (staticmethod, classmethod)):
            obj = obj.__func__
        if inspect.isfunction(obj) or isinstance(obj, property):
            names.append(name)
    return names


def reexports(modname: str = "runout") -> list[tuple[str, str]]:
    """The names a package exports from other modules, with each object's home.

    Parameters
    ----------
    modname : str
        A package of :data:`API_MODULES` (``runout`` by default).

    Returns
    -------
    list of tuple of (str, str)
        (exported name, the object's dotted home, e.g. ``runout.solver.simulate``) for the
        functions and classes of the package's ``__all__`` that are defined elsewhere.
    """
    module = importlib.import_module(modname)
    out = []
    for name in getattr(module, "__all__", ()):
        obj = getattr(module, name)
        if (inspect.isfunction(obj) or inspect.isclass(obj)) and obj.__module__ != modname:
            out.append((name, f"{obj.__module__}.{obj.__qualname__}"))
    return out


def public_objects() -> list[str]:
    """Every documented object of the API, as a dotted path numpydoc can import.

    Returns
    -------
    list of str
        ``module.function``, ``module.Class`` and ``module.Class.method`` paths.
    """
    paths = []
    for modname in API_MODULES:
        module = importlib.import_module(modname)
        for kind, name in module_objects(modname):
            paths.append(f"{modname}.{name}")
            if kind == "class":
                paths += [f"{modname}.{name}.{m}" for m in class_members(getattr(module, name))]
    return paths
