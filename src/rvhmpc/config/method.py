"""Which controller runs: the paper's problem, or rvhmpc's with its named departures from it.

The paper's controller (Doodeman et al., Sec. III-IV and Table I) is one switch: ``--method paper`` (or
``load_config(path, method="paper")``) reads :func:`method_overrides` ("paper") over the packaged default
before the user's file. It sets every field of a departure listed in :data:`DEPARTURES` back to the value
that removes the departure. ``--method rvhmpc`` is the packaged default, with every departure on.

Two kinds of difference from the paper are kept apart:

* :data:`DEPARTURES` change the paper's problem (the cost of eq. 7, the reference r(k + j)) or what the
  controller feeds forward beside it. Each one has a name, the fields that switch it off, and what it
  changes. :func:`departures` finds the ones a configuration has, and :func:`describe_method` writes the
  line every report carries.
* :data:`ARCHITECTURE` are extensions that the paper's own architecture (Fig. 4) also needs on a real
  vehicle. The paper leaves them unsaid or treats them as ideal (e.g. "we treat the rate tracking as
  instantaneous"). Both methods keep them; reports list them as such.

The state and input bounds, W and the touchdown tolerances are choices where the paper is silent
(docs/parameters.md). They are the same for both methods.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

__all__ = [
    "ARCHITECTURE",
    "DEPARTURES",
    "METHODS",
    "Departure",
    "departures",
    "describe_method",
    "method_name",
    "method_overrides",
    "method_summary",
]

#: The names of ``--method``.
METHODS = ("paper", "rvhmpc")


@dataclass(frozen=True)
class Departure:
    """One difference between a controller and the paper's.

    Attributes
    ----------
    name : str
        Short name, used in reports ("tube-offset").
    paper : mapping of section -> mapping of field -> value
        The fields (TOML spelling) at the values that remove the departure: the paper's controller.
    what : str
        What the departure changes, in one sentence.
    """

    name: str
    paper: Mapping[str, Mapping[str, Any]]
    what: str

    def present(self, cfg: Any) -> bool:
        """``cfg`` differs from the paper in at least one of this departure's fields."""
        return any(
            getattr(getattr(cfg, section), field) != value
            for section, table in self.paper.items()
            for field, value in table.items()
        )


#: Our departures from the paper's problem (docs/parameters.md, "The paper's controller and ours").
DEPARTURES: tuple[Departure, ...] = (
    Departure(
        "tube-offset",
        {"mpc": {"tube_offset_weight": 0.0}},
        "adds w ||x - z_0||^2_Q (w = mpc.tube_offset_weight) to the cost of eq. (7): the nominal start stays "
        "near the vehicle instead of anywhere in x - E",
    ),
    Departure(
        "terminal-tilt",
        {"mpc": {"terminal_tilt_weight": 0.0}},
        "adds mpc.terminal_tilt_weight to the tilt weight of Q_1, Q_2 on the plan's last "
        "mpc.terminal_tilt_steps stages: the thrust axis meets the deck normal before a foot touches",
    ),
    Departure(
        "descent",
        {"mission": {"descent": "none"}},
        "the reference closes on the deck along its normal at |v_z,land| over each plan's time to go "
        "(the paper's r(k + j) is fixed on the predicted deck)",
    ),
    Departure(
        "tilt-reference",
        {"control": {"tilt_reference": "acceleration"}},
        "the reference tilt states are those of a thrust axis along the deck normal, drag and wind "
        "estimate included (the paper's: the deck's tilt)",
    ),
    Departure(
        "disturbance-estimate",
        {"control": {"disturbance_observer_tau": 0.0}},
        "an estimate of the unmodelled acceleration (wind) is fed forward in the thrust and body rates, "
        "kept during the landing (control.estimate_while_landing); the paper leaves it to W",
    ),
    Departure(
        "drag-feedforward",
        {"control": {"drag_rate": 0.0, "drag_rate_z": 0.0}},
        "the known rotor drag is fed forward so eq. (11) stays exact for it (the paper leaves it to W)",
    ),
)

#: Extensions the paper's architecture needs on a real vehicle; kept by both methods.
ARCHITECTURE: tuple[tuple[str, str], ...] = (
    (
        "rate-lead",
        "the body-rate command leads by the rate loop's time constant "
        "(control.rate_time_constant): the paper treats rate tracking as instantaneous",
    ),
    (
        "hold-approach",
        "a position hold before the landing is enabled and an approach into the feasible "
        "set (mission.*): the paper's vehicle was flown there by hand",
    ),
    (
        "widened-search",
        "the horizon window widens when every candidate is infeasible, then a safe input "
        "(the paper's practical fallback, Sec. V-D)",
    ),
    (
        "delay-compensation",
        "with control.delay_compensation > 0 each step plans from the state predicted "
        "at the time its command takes effect (0 by default)",
    ),
)


def method_overrides(name: str) -> dict[str, dict[str, Any]]:
    """The fields (TOML spelling) that ``--method name`` reads over the packaged default.

    Raises
    ------
    ValueError
        An unknown method, naming the ones there are.
    """
    if name not in METHODS:
        raise ValueError(f"unknown method {name!r}; choose one of {', '.join(METHODS)}")
    out: dict[str, dict[str, Any]] = {}
    if name == "paper":
        for d in DEPARTURES:
            for section, table in d.paper.items():
                out.setdefault(section, {}).update(table)
    return out


def departures(cfg: Any) -> tuple[Departure, ...]:
    """The departures from the paper's controller that ``cfg`` has, in the order of :data:`DEPARTURES`."""
    return tuple(d for d in DEPARTURES if d.present(cfg))


def method_name(cfg: Any) -> str:
    """ "paper" when ``cfg`` has no departure, "rvhmpc" when it has all, else "rvhmpc (partial)"."""
    found = departures(cfg)
    if not found:
        return "paper"
    return "rvhmpc" if len(found) == len(DEPARTURES) else "rvhmpc (partial)"


def describe_method(cfg: Any) -> str:
    """One line for reports: the method and its departures from the paper's problem."""
    found = departures(cfg)
    if not found:
        return "method: paper (the paper's problem of eq. 7 and its reference; no departure)"
    names = ", ".join(d.name for d in found)
    return f"method: {method_name(cfg)}; departures from the paper: {names}"


def method_summary(cfg: Any) -> dict[str, Any]:
    """JSON-ready: the method, its departures with what each changes, the architecture extensions."""
    return {
        "method": method_name(cfg),
        "departures": [{"name": d.name, "what": d.what} for d in departures(cfg)],
        "architecture_extensions": [name for name, _ in ARCHITECTURE],
    }
