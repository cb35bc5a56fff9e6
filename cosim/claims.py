"""Claims of the papers (CLAIMS.md rows) as data: what to measure and the rule for ``holds``.

Each paper has a module ``cosim/claims_<paper>.py`` with ``CLAIMS`` (a list of
:class:`Claim`) and optionally ``report_section(out_dir, results, metrics)`` returning the
markdown lines of its part of ``report.md``. Scenario keys are paths relative to
``scenarios/`` without ``.toml`` (e.g. ``"auv/hover"``).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable


@dataclass(frozen=True)
class Claim:
    """One row of CLAIMS.md.

    ``measure(m)`` gets ``{scenario_key: metrics_dict}`` and returns the measured value;
    ``holds(value, ctx)`` gets it and a context with ``ctx.claims`` (``{claim_id: value}``
    of the claims before it) and ``ctx.metrics`` (as for ``measure``).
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


@dataclass(frozen=True)
class Measured:
    """A number the paper does not state: measured and shown, never judged (no rule, no status).

    ``measure(m)`` as for :class:`Claim`.
    """

    id: str
    what: str
    unit: str
    scenario: str
    measure: Callable
    method: str = ""


def _within(value, target, rel):
    return value is not None and abs(value - target) <= rel * abs(target)


def within(value, target, rel):
    """``|value - target| <= rel * |target|`` (False for a missing value)."""
    return value is not None and target is not None and abs(value - target) <= rel * abs(target)


def metric(scenario, name):
    """A ``measure`` function reading metric ``name`` of scenario key ``scenario``."""
    return lambda ms: ms[scenario][name]
