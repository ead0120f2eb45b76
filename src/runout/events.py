"""Catalogues of past events, and the rule that turns an event known only by its fall height,
runout and volume into a two-plane case.

An :class:`Event` has a name, a volume and the observed horizontal runout ``L`` from the
crown to the distal end [m].  Its path is either a case file (two planes, profile or DEM:
``case``) or built by :class:`EventRule` from the fall height ``H`` (crown to distal end)
and the volume.

Catalogue files (:func:`read_catalogue`):

* CSV with a header.  Our columns: ``name, volume_m3, H_m, L_m`` (``H_m`` only where an
  event has no case file) and optional ``case``
  (a ``.toml`` case file, relative to the catalogue), ``final_volume_m3`` (the observed
  volume after entrainment; the event's case file must have erodible zones), ``entrained_m3``
  and ``deposited_m3`` (the observed eroded volume and the volume deposited along the path,
  :data:`VOLUME_OBSERVATIONS`).  The layout of the compilation of
  Mitchell et al. (2019; header ``Event Name,H,L,Volume,...``, volume in 10^6 m3) is read
  as it is, so ``runout/data/events/canada_calibration.csv`` ships unchanged.
* TOML: ``[[event]]`` tables with the same keys, and an optional ``[rule]`` table (the
  fields of :class:`EventRule`).

The built-in catalogue ``canada`` is that file (24 Canadian rock avalanches; its
``SOURCE.md`` is beside it).
"""

from __future__ import annotations

import csv
import hashlib
import math
from dataclasses import dataclass, field, fields, replace
from pathlib import Path as FsPath
from typing import Any

from .cases import DATA, resolve
from .paths import Planes
from .scenario import Scenario
from .params import Params, ParameterError, interval_text
from .balance import BALANCE_KEYS, check_balance

BUILTIN = {"canada": DATA / "events" / "canada_calibration.csv"}


@dataclass(frozen=True)
class EventRule:
    """How an event given by fall height ``H`` and volume ``V`` becomes two planes.

    Placement: the crown (the upper rear corner of the block, as in
    :func:`runout.outcome.end_geometry`) lies ``H`` above the toe, so that on a flat runout
    the fall height from the crown to a distal end on the runout plane is ``H`` exactly.
    (On an inclined runout the fall height is taken as the crown's height above the toe.)
    The rear of the block is then ``S = (H - H_block cos theta) / sin theta`` up the slope
    from the toe.  A block longer than ``S`` is shortened to ``S`` (its front then starts at
    the toe; the volume is kept by widening it): :attr:`ShapedEvent.shortened` says so.
    Each field is an assumption, in user units (degrees, metres); ``RANGES`` holds their
    allowed ranges and ``PRIORS`` the priors offered with ``--rule-prior NAME``.

    Parameters
    ----------
    theta : float, optional
        The source slope (slope 1), from the crown down to the toe [deg], in (0, 90); default 35.
    alpha : float, optional
        The runout slope (slope 2) [deg], in (-theta, 90); 0, the default, is flat.
    length_ratio : float, optional
        The block's length over ``V^(1/3)`` [-]: ``l = length_ratio V^(1/3)``; default 3.2.
    thickness_ratio : float, optional
        The block's height over ``V^(1/3)`` [-]: ``H_block = thickness_ratio V^(1/3)``, basal
        area ``Omega = V / H_block``; default 0.125.  The defaults 3.2 and 0.125 are the release
        block of the Frank slide on its DEM (36.0e6 m3, l = 1049 m, H = 41.6 m; docs/cases.md).
    d_w_ratio : float, optional
        Water table depth over block height [-], ``d_w = d_w_ratio H_block``, in [0, 1]; 1
        (default) is dry, 0 saturated (eq. 40).

    Raises
    ------
    runout.params.ParameterError
        A field outside its range (the message names it and the range).
    """

    # the parameters the rule sets for every event (from its H and V): a shared value of them is refused
    SETS = {"l": "the block's length, length_ratio V^(1/3)", "H": "the block's height, thickness_ratio V^(1/3)",
            "Omega": "the basal area, V / H_block", "d_w": "the water table, d_w_ratio H_block (--rule d_w_ratio=...)"}

    # The rule's unknowns (--rule-prior NAME=KIND(a,b)): each field's allowed range as
    # (low, high, closed) and the prior offered with --rule-prior NAME (docs/backanalysis.md,
    # "The rule's unknowns", gives the reasoning; none is a fit to a compilation).
    RANGES = {"theta": (0.0, 90.0, False), "alpha": (-90.0, 90.0, False), "length_ratio": (0.0, 1e3, False),
              "thickness_ratio": (0.0, 1e2, False), "d_w_ratio": (0.0, 1.0, True)}
    PRIORS = {"theta": "uniform(25, 45)", "alpha": "uniform(-5, 5)", "length_ratio": "lognormal(3.2, 0.3)",
              "thickness_ratio": "lognormal(0.125, 0.3)", "d_w_ratio": "uniform(0.5, 1)"}

    theta: float = 35.0
    alpha: float = 0.0
    length_ratio: float = 3.2
    thickness_ratio: float = 0.125
    d_w_ratio: float = 1.0

    def __post_init__(self):
        for name, (lo, hi, closed) in self.RANGES.items():
            v = getattr(self, name)
            lo = max(lo, -self.theta) if name == "alpha" else lo
            ok = not isinstance(v, bool) and isinstance(v, (int, float)) and ((lo <= v <= hi) if closed else (lo < v < hi))
            if not ok:
                raise ParameterError(f"event rule {name!r} = {v!r} is outside the allowed range {interval_text(lo, hi, not closed, not closed)}"
                                     + (" (alpha must exceed -theta)" if name == "alpha" else ""))

    def block(self, V: float) -> tuple[float, float, float]:
        """The block of a volume before any shortening: ``(l, H_block, Omega)``.

        Parameters
        ----------
        V : float
            Volume [m^3].

        Returns
        -------
        tuple of (float, float, float)
            Length [m], height [m] and basal area [m^2].
        """
        a = V ** (1.0 / 3.0)
        h = self.thickness_ratio * a
        return self.length_ratio * a, h, V / h

    def scenario(self, name: str, H: float, V: float, base: Params) -> tuple[Scenario, bool]:
        """The two-plane scenario of an event, and whether the block had to be shortened.

        Parameters
        ----------
        name : str
            The event's name (for the error message).
        H : float
            Fall height, crown to distal end [m].
        V : float
            Volume [m^3].
        base : runout.params.Params
            The materials; the rule sets ``l``, ``H``, ``Omega`` and ``d_w``.

        Returns
        -------
        scenario : runout.scenario.Scenario
            The two planes and the parameters.
        shortened : bool
            Whether the block was shortened to fit above the toe.

        Raises
        ------
        runout.params.ParameterError
            The block is higher than the fall height.
        """
        l, hb, omega = self.block(V)
        th = math.radians(self.theta)
        S = (H - hb * math.cos(th)) / math.sin(th)  # rear of the block to the toe, along slope 1
        if not S > 0.0:
            raise ParameterError(f"event {name!r}: the block ({hb:.4g} m high from V = {V:.4g} m3) is higher than the fall height H = {H:g} m")
        shortened = l > S
        l = min(l, S)
        params = base.replace(l=l, H=hb, Omega=V / hb, d_w=self.d_w_ratio * hb)
        return Scenario(Planes(self.theta, self.alpha, S - 0.5 * l), params), shortened


def rule_key(key: str) -> tuple[str, str | None, str | None]:
    """A rule prior's key, ``FIELD`` or ``FIELD@COLUMN=CLASS``, as ``(field, column, class)``.

    Parameters
    ----------
    key : str
        The key of ``--rule-prior``.

    Returns
    -------
    tuple of (str, str or None, str or None)
        The rule field, and the catalogue column and class of its condition (``None, None``
        without one).

    Raises
    ------
    runout.params.ParameterError
        Not a field of :class:`EventRule`, or a malformed condition (the message names the key
        and the form).
    """
    name, at, cond = key.partition("@")
    if name not in EventRule.RANGES:
        raise ParameterError(f"--rule-prior {name!r}: not a field of the event rule; choose one of {', '.join(EventRule.RANGES)}")
    if not at:
        return name, None, None
    col, eq, cls = cond.partition("=")
    if not (eq and col.strip() and cls.strip()):
        raise ParameterError(f"--rule-prior {key!r}: a condition is @COLUMN=CLASS, e.g. d_w_ratio=uniform(0, 1)@Substrate=Saturated")
    return name, col.strip(), cls.strip()


@dataclass(frozen=True)
class Event:
    """One past event.

    Parameters
    ----------
    name : str
        The event's name (unique in its catalogue).
    V : float
        Volume [m^3].
    L : float or None
        Observed horizontal runout, crown to distal end [m]; None for a new site (prediction).
    H : float, optional
        Fall height, crown to distal end [m], when known (needed without a case file).
    case : str, optional
        A case file (``.toml``) with the event's path.
    attrs : tuple of (str, str), optional
        The catalogue's other columns, as (column, text) pairs (e.g. Mitchell et al.'s
        Confinement).
    V_final : float, optional
        Observed final volume [m^3] (entrainment; its case file's path must have erodible zones).
    V_eroded : float, optional
        Observed eroded volume [m^3] (a catalogue's ``entrained_m3``).
    V_deposited : float, optional
        Observed volume deposited along the path [m^3] (a catalogue's ``deposited_m3``).
    balance : tuple of numpy.ndarray, optional
        Observed along-path balance ``(edges [m], eroded [m^3], deposited [m^3])`` per bin of
        path coordinate (a TOML catalogue's :data:`runout.balance.BALANCE_KEYS`).
    """

    name: str
    V: float
    L: float | None
    H: float | None = None
    case: str | None = None
    attrs: tuple = ()  # the catalogue's other columns, as (column, text) pairs (e.g. Mitchell et al.'s Confinement)
    V_final: float | None = None  # observed final volume [m3] (entrainment; its case file's path must have erodible zones)
    V_eroded: float | None = None  # observed eroded volume [m3] (its case file's path must have erodible zones)
    V_deposited: float | None = None  # observed volume deposited along the path [m3] (the deposition law, D_s > 0)
    balance: tuple | None = field(default=None, compare=False)  # observed (edges [m], eroded [m3], deposited [m3]) per bin

    def attr(self, column: str, raw: bool = False) -> str | None:
        """The text of one of the catalogue's other columns.

        Parameters
        ----------
        column : str
            The column's name, case-insensitive.
        raw : bool, optional
            The text as read, surrounding whitespace kept (:meth:`Catalogue.classes` compares
            spellings); default: stripped, and None where blank.

        Returns
        -------
        str or None
            The text, or None if absent (or blank, unless ``raw``).
        """
        for k, v in self.attrs:
            if k.lower() == column.lower():
                return v if raw else v.strip() or None
        return None


@dataclass(frozen=True)
class ShapedEvent:
    """An event with the scenario it runs as.

    Parameters
    ----------
    event : Event
        The event.
    scenario : runout.scenario.Scenario
        Its path and parameters (from its case file or by the rule).
    shortened : bool, optional
        Whether the rule shortened the block to fit above the toe.
    """

    event: Event
    scenario: Scenario
    shortened: bool = False


@dataclass(frozen=True)
class Catalogue:
    """A catalogue of past events, with the rule that shapes the events without a case file.

    Read one with :func:`read_catalogue`.

    Parameters
    ----------
    events : tuple of Event
        The events.
    rule : EventRule, optional
        The rule for the events given by ``H`` and ``V`` (default: :class:`EventRule`'s defaults).
    source : str, optional
        Where the catalogue was read from.
    digest : str, optional
        The first 16 hex digits of the SHA-256 of the file's bytes (names a back-analysis).
    likelihood : tuple of str or None, optional
        The terms of a back-analysis's likelihood a TOML catalogue asks for (its top-level
        ``likelihood``; :data:`runout.inference.backanalysis.LIKELIHOOD_TERMS`); None: the default.
    """
    events: tuple[Event, ...]
    rule: EventRule = field(default_factory=EventRule)
    source: str = ""
    digest: str = ""
    likelihood: tuple | None = None

    def __len__(self):
        return len(self.events)

    @property
    def names(self) -> list[str]:
        """The events' names, in the catalogue's order.

        Returns
        -------
        list of str
            The names.
        """
        return [e.name for e in self.events]

    def classes(self, column: str) -> list[str]:
        """The classes of one of the catalogue's other columns: its distinct values, sorted.

        The one rule of a class: its text with surrounding whitespace stripped
        (:meth:`Event.attr`), compared exactly (a column's name is case-insensitive, a class
        is not).  Two texts of the column that differ only in case or surrounding whitespace
        (``Frontal`` and ``frontal ``, ``a`` and ``A``, ``Frontal`` and ``Frontal ``) are
        refused: neither merged nor kept as two classes, since which was meant is for the
        catalogue's author to say.  Every reader of a column's classes (``--groups``,
        ``--group-by``, a rule prior's ``@COLUMN=CLASS``, the between-site spread, a
        hierarchical posterior's sites) checks the catalogue here.

        Parameters
        ----------
        column : str
            The column's name, case-insensitive.

        Returns
        -------
        list of str
            The classes (events with no value have none).

        Raises
        ------
        runout.params.ParameterError
            Two spellings of one class (the message names the column and both).
        """
        seen: dict[str, str] = {}
        for e in self.events:
            raw = e.attr(column, raw=True)
            if raw is None or not raw.strip():
                continue
            first = seen.setdefault(raw.strip().casefold(), raw)
            if first != raw:
                name = next(k for k, _ in e.attrs if k.lower() == column.lower())  # as the catalogue spells it
                raise ParameterError(f"column {name!r} of {self.source or 'the catalogue'}: the classes {first!r} and {raw!r} differ only in "
                                     "case or surrounding whitespace; classes are compared exactly, so spell them alike")
        return sorted(v.strip() for v in seen.values())

    def subset(self, keep) -> "Catalogue":
        """The catalogue of the events at some indices.

        Parameters
        ----------
        keep : iterable of int
            Indices into :attr:`events`.

        Returns
        -------
        Catalogue
            The same rule, source and digest, with those events.
        """
        return replace(self, events=tuple(self.events[i] for i in keep))

    def with_rule(self, **changes) -> "Catalogue":
        """The catalogue with some fields of its rule changed.

        Parameters
        ----------
        **changes
            Fields of :class:`EventRule` and their new values (user units).

        Returns
        -------
        Catalogue
            A new catalogue (this one, without changes).

        Raises
        ------
        runout.params.ParameterError
            A value outside its range.
        """
        return replace(self, rule=replace(self.rule, **changes)) if changes else self

    def variants(self, base: Params | None, priors: dict, draws: int, given=None) -> tuple[list[ShapedEvent], list[int]]:
        """The rule's unknowns carried: each event built by the rule becomes ``draws`` events.

        One event per point of a Latin hypercube (McKay et al. 1979) in the priors, seeded by
        the event's name so that an event gets the same points in every fold; an event with a
        case file (its path is known), or to which no prior applies (:meth:`applicable`), stays
        one.  The likelihood averages over an event's variants (a Monte Carlo marginal, exact as
        ``draws`` grows); ``alpha`` draws at or below ``-theta`` are moved just above it.

        Parameters
        ----------
        base : runout.params.Params or None
            The materials of the events built by the rule (None: the defaults).
        priors : dict
            ``{key: runout.distributions.Distribution}``, keys as :func:`rule_key` reads them.
        draws : int
            Points of the hypercube per event.
        given : iterable of str, optional
            The names of ``base`` shared by every event, a case file's too (:meth:`shaped`).

        Returns
        -------
        variants : list of ShapedEvent
            The shaped variants.
        owner : list of int
            For each variant, the index of its event.

        References
        ----------
        .. [1] McKay, M. D., Beckman, R. J. and Conover, W. J. (1979), A comparison of three methods for selecting values of input variables in the analysis of output from a computer code, Technometrics 21(2), 239-245.
        """
        from scipy.stats import qmc

        base = base or Params()
        nominal = self.shaped(base, given)
        out, owner = [], []
        for i, (e, sh) in enumerate(zip(self.events, nominal)):
            mine = self.applicable(priors, e)
            names = list(mine)
            if e.case is not None or not names:
                out.append(sh)
                owner.append(i)
                continue
            u = qmc.LatinHypercube(d=len(names), seed=int.from_bytes(hashlib.sha256(e.name.encode()).digest()[:4], "little")).random(draws)
            for k in range(draws):
                vals = {n: float(mine[n].ppf(u[k, j])) for j, n in enumerate(names)}
                th = vals.get("theta", self.rule.theta)
                if "alpha" in vals and vals["alpha"] <= -th:
                    vals["alpha"] = math.nextafter(-th, 0.0)
                rule = replace(self.rule, **vals)
                sc, short = rule.scenario(e.name, e.H, e.V, base)
                out.append(ShapedEvent(e, sc, short))
                owner.append(i)
        return out, owner

    @staticmethod
    def applicable(priors: dict, event: "Event") -> dict:
        """The rule priors that apply to an event.

        A key ``FIELD`` applies to every event; ``FIELD@COLUMN=CLASS`` only to events of that
        class, and before the unconditioned one (a documented mapping from a catalogue column,
        docs/backanalysis.md).

        Parameters
        ----------
        priors : dict
            ``{key: prior}``, keys as :func:`rule_key` reads them.
        event : Event
            The event.

        Returns
        -------
        dict
            ``{field: prior}``.
        """
        out = {}
        for key, prior in priors.items():
            name, col, cls = rule_key(key)
            if col is not None and event.attr(col) == cls:
                out[name] = prior
        for key, prior in priors.items():
            name, col, _ = rule_key(key)
            if col is None:
                out.setdefault(name, prior)
        return out

    def shaped(self, base: Params | None = None, given=None) -> list[ShapedEvent]:
        """Every event's scenario: from its case file, or by the rule with the given materials.

        An event with a case file keeps the case's materials, its path, block and water table,
        except the names in ``given`` (the values shared by all events, ``--set``), which
        ``base`` overrides; the fitted parameters replace both when the model runs.  Events of
        one catalogue may so run with different fixed materials (docs/backanalysis.md).  An
        event built by the rule takes every material from ``base``.

        Parameters
        ----------
        base : runout.params.Params, optional
            The materials (default: the defaults).
        given : iterable of str, optional
            The names of ``base`` that override a case file's values (:func:`shared_names`;
            None: those that differ from the defaults).  The parameters the rule sets per
            event (:attr:`EventRule.SETS`) are never taken from ``base``.

        Returns
        -------
        list of ShapedEvent
            One per event, in order.

        Raises
        ------
        runout.params.ParameterError
            A case file whose block (Omega H) differs from the event's volume by more than 1%.
        """
        base = base or Params()
        shared = {k: base.values[k] for k in shared_names(base, given) if k not in self.rule.SETS}
        out = []
        for e in self.events:
            if e.case is not None:
                sc = resolve(e.case)
                v_case = sc.params.Omega * sc.params.H
                if abs(v_case - e.V) > 0.01 * e.V:
                    raise ParameterError(f"event {e.name!r}: the volume {e.V:.4g} m3 differs from its case file's block (Omega H = {v_case:.4g} m3)")
                out.append(ShapedEvent(e, sc.replace(**shared) if shared else sc))
            else:
                sc, short = self.rule.scenario(e.name, e.H, e.V, base)
                out.append(ShapedEvent(e, sc, short))
        return out


def shared_names(base: Params, given=None) -> tuple[str, ...]:
    """The names of the shared materials that override an event's case file.

    Parameters
    ----------
    base : runout.params.Params
        The shared materials.
    given : iterable of str, optional
        The names set (``--set``); None: those of ``base`` whose value differs from the
        default (a value set equal to its default cannot be told from one left at it: give
        ``given`` to share it).

    Returns
    -------
    tuple of str
        The names, in the order of :data:`runout.params.PARAMETERS`.

    Raises
    ------
    runout.params.ParameterError
        A name that is not a parameter.
    """
    from .params import PARAMETERS

    if given is None:
        return tuple(k for k, v in base.values.items() if v != PARAMETERS[k].default)
    given = set(given)
    unknown = sorted(given - set(PARAMETERS))
    if unknown:
        raise ParameterError(f"shared materials: {', '.join(map(repr, unknown))} is not a parameter (runout params lists them)")
    return tuple(k for k in PARAMETERS if k in given)


#: the largest volume a catalogue may give [m3]: ten times the largest known subaerial landslides (Saidmarreh,
#: about 4e10 m3; Heart Mountain, order 1e11 m3).  Beyond it is a unit slip (m3 in the Mitchell et al.
#: layout's column of 10^6 m3 reads a million times too large), not an event.
VOLUME_MAX_M3 = 1e12


def _number(where: str, key: str, text: Any, scale: float = 1.0, required: bool = True, top: float | None = None,
            unit: str = "") -> float | None:
    """A catalogue's positive finite number in SI (``text`` times ``scale``), at most ``top``; None when blank and not required."""
    if text is None or (isinstance(text, str) and not text.strip()):
        if required:
            raise ParameterError(f"{where}: {key} is missing")
        return None
    if isinstance(text, bool):
        raise ParameterError(f"{where}: {key} must be a number; got {text!r}")
    try:
        v = float(text)
    except (TypeError, ValueError):
        raise ParameterError(f"{where}: {key} must be a number; got {text!r}") from None
    if not (math.isfinite(v) and v > 0.0):
        raise ParameterError(f"{where}: {key} must be a positive finite number; got {text!r}")
    if top is not None and v * scale > top:
        given = f" ({text} in a column of {scale:g} {unit})" if scale != 1.0 else ""
        raise ParameterError(f"{where}: {key} {v * scale:g} {unit}{given} is outside the allowed range (0, {top:g}] {unit}, beyond the "
                             "largest known landslides: is the column in other units?")
    return v * scale


# The volumes a catalogue may give for an event: Event field -> (column, the summary output it observes,
# runout.outcome.OUTPUTS).  Each enters a back-analysis's likelihood as log10-normal about the model's
# (docs/backanalysis.md, the likelihood; docs/entrainment.md, the S-1000 case).
VOLUME_OBSERVATIONS = {"V_final": ("final_volume_m3", "volume_final_m3"), "V_eroded": ("entrained_m3", "entrained_m3"),
                       "V_deposited": ("deposited_m3", "deposited_m3")}
# header names: ours, and those of the Mitchell et al. (2019) compilation (volume in 10^6 m3)
_OURS = {"name": "name", "volume_m3": "V", "h_m": "H", "l_m": "L", "case": "case", **{c: f for f, (c, _o) in VOLUME_OBSERVATIONS.items()}}
_TOML = {"name": "name", "volume_m3": "V", "H_m": "H", "L_m": "L", "case": "case", **{c: f for f, (c, _o) in VOLUME_OBSERVATIONS.items()},
         **{k: k for k in BALANCE_KEYS}}  # a TOML catalogue's event may give its along-path balance (lists)
_MITCHELL = {"event name": "name", "volume": "V", "h": "H", "l": "L"}


def _event(where: str, row: dict, base_dir: FsPath, volume_scale: float, attrs: tuple = ()) -> Event:
    name = str(row.get("name") or "").strip()
    if not name:
        raise ParameterError(f"{where}: the event has no name")
    case = row.get("case")
    case = str(case).strip() if case not in (None, "") else None
    if case is not None:
        if not case.endswith(".toml"):
            raise ParameterError(f"{where}: case = {case!r} must be a .toml case file")
        case = str((base_dir / case).resolve())
    V = _number(where, "the volume", row.get("V"), volume_scale, top=VOLUME_MAX_M3, unit="m3")
    L = _number(where, "the runout L", row.get("L"), required=False)
    H = _number(where, "the fall height H", row.get("H"), required=False)
    if H is None and case is None:
        raise ParameterError(f"{where}: the fall height H is missing; the event rule needs it where an event has no case file")
    V_final = _number(where, "the final volume", row.get("V_final"), volume_scale, required=False, top=VOLUME_MAX_M3, unit="m3")
    more = {f: _number(where, f"the {c}", row.get(f), volume_scale, required=False, top=VOLUME_MAX_M3, unit="m3")
            for f, (c, _o) in VOLUME_OBSERVATIONS.items() if f != "V_final"}
    given = [k for k in BALANCE_KEYS if row.get(k) is not None]
    if given and len(given) != len(BALANCE_KEYS):
        raise ParameterError(f"{where}: the along-path balance needs {', '.join(BALANCE_KEYS)} together; got only {', '.join(given)}")
    if given and case is None:
        raise ParameterError(f"{where}: an along-path balance is a position along a path: give the event its case file (case = ...)")
    balance = check_balance(*(row[k] for k in BALANCE_KEYS), where) if given else None
    return Event(name, V, L, H, case, attrs, V_final, **more, balance=balance)


def read_catalogue(source: str | FsPath, require_L: bool = True) -> Catalogue:
    """A catalogue from a CSV or TOML file, or the built-in ``canada``; errors name the file and row.

    Parameters
    ----------
    source : str or path
        A ``.csv`` or ``.toml`` file, or a built-in name (:data:`BUILTIN`).
    require_L : bool
        Whether the observed runout ``L`` [m] must be a column (a back-analysis and a
        leave-one-out need it); a catalogue of new sites for ``runout predict`` has none.

    Returns
    -------
    Catalogue
        The events, the rule (a TOML file's ``[rule]``) and the file's digest.

    Raises
    ------
    runout.params.ParameterError
        A missing, unreadable or empty file, an unknown key or column, a bad value (the
        message names the file and the row), or a name that appears twice.
    """
    path = BUILTIN.get(str(source), FsPath(source))
    where0 = f"catalogue {str(source)!r}"
    if path.is_dir():
        raise ParameterError(f"{where0} is a directory, not a file")
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise ParameterError(f"{where0} not found (give a .csv or .toml file, or the built-in 'canada')") from None
    except OSError as exc:
        raise ParameterError(f"{where0} cannot be read: {exc.strerror}") from None
    rule, likelihood = EventRule(), None
    if path.suffix.lower() == ".toml":
        from . import io

        data = io.read_toml(path, "catalogue")
        unknown = set(data) - {"event", "rule", "likelihood"}
        if unknown:
            raise ParameterError(f"{where0}: unknown key(s) {', '.join(sorted(unknown))}; a catalogue has [[event]] tables, a [rule] table "
                                 "and a likelihood")
        likelihood = data.get("likelihood")
        if likelihood is not None and not (isinstance(likelihood, list) and likelihood and all(isinstance(t, str) for t in likelihood)):
            raise ParameterError(f"{where0}: likelihood = {likelihood!r} must be a list of the likelihood's terms, e.g. [\"runout\", \"balance\"]")
        rows = data.get("event")
        if not isinstance(rows, list) or not all(isinstance(r, dict) for r in rows):
            raise ParameterError(f"{where0}: give the events as [[event]] tables")
        if "rule" in data:
            known = {f.name for f in fields(EventRule)}
            if not isinstance(data["rule"], dict) or set(data["rule"]) - known:
                raise ParameterError(f"{where0}: [rule] takes {', '.join(sorted(known))}")
            rule = EventRule(**data["rule"])
        events = []
        for k, r in enumerate(rows, start=1):
            bad = set(r) - set(_TOML)
            if bad:
                raise ParameterError(f"{where0}, event {k}: unknown key(s) {', '.join(sorted(bad))}; allowed: {', '.join(_TOML)}")
            events.append(_event(f"{where0}, event {k}", {_TOML[key]: v for key, v in r.items()}, path.parent, 1.0))
    else:
        try:
            text = raw.decode("utf-8-sig")
        except UnicodeDecodeError:
            raise ParameterError(f"{where0} is not UTF-8 text") from None
        reader = list(csv.reader(text.splitlines()))
        if not reader:
            raise ParameterError(f"{where0} is empty")
        header = [h.strip().lower() for h in reader[0]]
        for sep in (";", "\t"):
            if len(header) == 1 and sep in header[0]:
                raise ParameterError(f"{where0}: its columns are separated by {sep!r}; a catalogue is comma-separated (save it as CSV "
                                     "with commas, and a point as the decimal mark)")
        names = _MITCHELL if "event name" in header else _OURS
        scale = 1e6 if names is _MITCHELL else 1.0
        shown = {"h_m": "H_m", "l_m": "L_m", "h": "H", "l": "L", "event name": "Event Name", "volume": "Volume"}
        optional = ({"case"} | {c for c, _o in VOLUME_OBSERVATIONS.values()} | (set() if require_L else {"l_m", "l"})
                    | ({"h_m"} if "case" in header else set()))  # with case files, H is needed only on the rows without one (_event)
        missing = [shown.get(h, h) for h in names if h not in optional and h not in header]
        if missing:
            raise ParameterError(f"{where0}: the header lacks {', '.join(missing)} (columns: name, volume_m3, H_m, L_m and optional case, "
                                 f"{', '.join(c for c, _o in VOLUME_OBSERVATIONS.values())}; "
                                 "or the layout of Mitchell et al. 2019: Event Name, H, L, Volume in 10^6 m3)")
        events = []
        for k, r in enumerate(reader[1:], start=2):
            if not any(c.strip() for c in r):
                continue
            if len(r) != len(header):
                raise ParameterError(f"{where0}, line {k}: {len(r)} values for {len(header)} columns")
            row = {names[h]: v for h, v in zip(header, r) if h in names}
            extra = tuple((h0.strip(), v) for h0, h, v in zip(reader[0], header, r) if h not in names)
            events.append(_event(f"{where0}, line {k}", row, path.parent, scale, extra))
    if not events:
        raise ParameterError(f"{where0} holds no event")
    seen = set()
    for e in events:
        if e.name in seen:
            raise ParameterError(f"{where0}: event name {e.name!r} appears twice")
        seen.add(e.name)
    return Catalogue(tuple(events), rule, str(source), hashlib.sha256(raw).hexdigest()[:16], likelihood=tuple(likelihood) if likelihood else None)


def is_catalogue(source: str) -> bool:
    """Whether ``source`` names a catalogue rather than a case.

    A built-in catalogue, a ``.csv``, or a ``.toml`` file with ``[[event]]`` tables.

    Parameters
    ----------
    source : str
        A name or a file.

    Returns
    -------
    bool
        True for a catalogue.
    """
    if source in BUILTIN or source.lower().endswith(".csv"):
        return True
    if source.lower().endswith(".toml") and FsPath(source).is_file():
        from . import io

        return "event" in io.read_toml(source, "case or catalogue")
    return False
