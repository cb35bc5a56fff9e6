"""The papers' claims as data: the paper's statement, what is measured, the rule, the status.

A paper module (``cosim/reproduction/papers/<paper>.py``) exports ``CLAIMS`` (a list of :class:`Claim`: statements the paper makes, each with the
paper's number or stated fact), ``MEASURED`` (a list of :class:`Measured`: numbers the
project measures that the paper does not state; they are not claims) and optionally
``report_section(out_dir, results, metrics)`` returning the markdown lines of its part of
``report.md``. Scenario keys are paths relative to ``scenarios/`` without ``.toml`` (e.g.
``"auv/hover"``).

Status of a claim (:meth:`Claim.status`):

``not comparable``
    ``not_comparable`` gives a reason (the rule is not applied);
``calibrated``
    a parameter of the model was set from this very number, so agreement proves nothing;
``implied``
    the value follows from the paper's own design (its gains, its model, another row)
    without the simulation; ``implied_by`` names what it is derived from, so agreement is
    no evidence from the simulation;
``reproduced``
    the rule holds on the measured value;
``differs``
    the rule does not hold; ``why_not`` gives the reason, checked by a re-run.

Kinds of rule (``Claim.kind``; each paper module declares, once in its header, the one
relative tolerance of its numeric rows and why):

``numeric``
    the paper states a number: the measured value lies within the paper's declared
    relative tolerance of it (:func:`numeric_rule`); a number the paper states as a bound
    ("within 0.1 s", "more than 80 mm") is the bound moved outward by the same tolerance
    (:func:`bound_rule`);
``qualitative``
    the paper states no number: the row gets a numeric rule, declared before its value is
    computed (a rule changed after its value was seen says so in ``rule_changed``);
``ranking``
    an order or a ratio between two measured values, a row of its own.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

#: the statuses of a claim, in the order the report counts them
STATUSES = ("reproduced", "differs", "calibrated", "implied", "not comparable")
#: the kinds of rule (see the module docstring)
KINDS = ("numeric", "qualitative", "ranking")


@dataclass(frozen=True)
class Claim:
    """One statement of a paper and how the project checks it.

    ``measure(m)`` gets ``{scenario_key: metrics_dict}`` and returns the measured value;
    ``holds(value, ctx)`` gets it and a context with ``ctx.claims`` (``{claim_id: value}``
    of the claims before it) and ``ctx.metrics`` (as for ``measure``). Rows are written
    with keywords; the first nine fields keep their old order so that rows written
    positionally still load, and ``statement``/``source`` default to ``""`` for rows that
    do not give them yet.
    """

    id: str
    paper: object
    unit: str
    scenario: str
    measure: Callable
    holds: Callable
    rule: str
    method: str = ""
    why_not: str = ""
    statement: str = ""
    source: str = ""
    calibrated: bool = False
    not_comparable: str = ""
    kind: str = ""
    implied_by: str = ""
    rule_changed: str = ""

    def __post_init__(self):
        if self.kind and self.kind not in KINDS:
            raise ValueError(f"Claim {self.id}: kind must be one of {', '.join(KINDS)}, got {self.kind!r}")

    def status(self, ok):
        """The row's status given the rule's verdict ``ok`` (see the module docstring)."""
        if self.not_comparable:
            return "not comparable"
        if self.calibrated:
            return "calibrated"
        if self.implied_by:
            return "implied"
        return "reproduced" if ok else "differs"


@dataclass(frozen=True)
class Measured:
    """A number the project measures that the paper does not state (not a claim)."""

    id: str
    what: str
    unit: str
    scenario: str
    measure: Callable
    method: str = ""


def within(value, target, rel):
    """``|value - target| <= rel * |target|`` (False for a missing value)."""
    return value is not None and target is not None and abs(value - target) <= rel * abs(target)


def _pct(rel):
    return f"{100 * rel:.0f} %"


def numeric_rule(target, rel):
    """``(holds, rule)`` of a numeric statement: within ``rel`` of ``target`` (a number, or a
    list checked element by element)."""
    if isinstance(target, (list, tuple)):
        target = list(target)

        def holds(v, _):
            return (isinstance(v, list) and len(v) == len(target)
                    and all(within(a, b, rel) for a, b in zip(v, target)))
        return holds, f"each element within {_pct(rel)} of the paper's"
    return (lambda v, _: within(v, target, rel)), f"within {_pct(rel)} of {target:g}"


def bound_rule(bound, rel, *, above):
    """``(holds, rule)`` of a number the paper states as a bound: ``v >= bound (1 - rel)``
    (``above``, "more than") or ``v <= bound (1 + rel)`` ("within", "at most")."""
    if above:
        lim = bound * (1.0 - rel)
        return (lambda v, _: v is not None and v >= lim), f">= {lim:g} (the paper's > {bound:g}, less {_pct(rel)})"
    lim = bound * (1.0 + rel)
    return (lambda v, _: v is not None and v <= lim), f"<= {lim:g} (the paper's <= {bound:g}, plus {_pct(rel)})"


def metric(scenario, name):
    """A ``measure`` function reading metric ``name`` of scenario key ``scenario``."""
    return lambda ms: ms[scenario][name]


def count_line(statuses):
    """The report's opening line: ``reproduced N, differs M, calibrated K, implied I, not
    comparable L``."""
    statuses = list(statuses)
    return ", ".join(f"{s} {statuses.count(s)}" for s in STATUSES)
