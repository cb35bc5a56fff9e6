"""The papers' claims as data: the paper's statement, what is measured, the rule, the status.

A paper module (``cosim/papers/<paper>.py``) exports ``CLAIMS`` (a list of :class:`Claim`: statements the paper makes, each with the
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
``reproduced``
    the rule holds on the measured value;
``differs``
    the rule does not hold; ``why_not`` gives the reason, checked by a re-run.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

#: the statuses of a claim, in the order the report counts them
STATUSES = ("reproduced", "differs", "calibrated", "not comparable")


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

    def status(self, ok):
        """The row's status given the rule's verdict ``ok`` (see the module docstring)."""
        if self.not_comparable:
            return "not comparable"
        if self.calibrated:
            return "calibrated"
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


def metric(scenario, name):
    """A ``measure`` function reading metric ``name`` of scenario key ``scenario``."""
    return lambda ms: ms[scenario][name]


def count_line(statuses):
    """The report's opening line: ``reproduced N, differs M, calibrated K, not comparable L``."""
    statuses = list(statuses)
    return ", ".join(f"{s} {statuses.count(s)}" for s in STATUSES)
