"""The safety state machine: armed -> triggered -> deploying -> deployed, and fault.

::

    ARMED --trigger(deploy)--> TRIGGERED --stopper moving--> DEPLOYING --stopper at end--> DEPLOYED
      |                            |                             |                           |
      |                            +------ no motion / not at end within deploy_timeout_s -----> FAULT
      +--trigger(fault)-------------------------------------------------------------------------> FAULT
    FAULT (no deploy yet) --trigger(deploy)--> TRIGGERED (the fault cause is kept in fault_cause)
    DEPLOYED / FAULT --reset (refused while a trigger condition holds)--> ARMED

The deploy command is latched from TRIGGERED on, through FAULT, until an accepted reset. A reset is refused
while the deploy is in progress (TRIGGERED, DEPLOYING) or while any trigger condition still holds. A deploy
that follows a fault-only reaction is supervised like any other (before, the state stayed FAULT: no
deploying/deployed events, no stopper timeout, and a reset was accepted while the mass travelled). Every
change is an :class:`Event`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

__all__ = ["ARMED", "DEPLOYED", "DEPLOYING", "FAULT", "STATES", "TRIGGERED", "Event", "SafetyStateMachine"]

ARMED = "armed"
TRIGGERED = "triggered"
DEPLOYING = "deploying"
DEPLOYED = "deployed"
FAULT = "fault"
STATES = (ARMED, TRIGGERED, DEPLOYING, DEPLOYED, FAULT)


@dataclass(frozen=True, slots=True)
class Event:
    """One safety event.

    ``kind`` is one of ``trigger`` (a trigger condition became true; cause = the trigger),
    ``deploy`` (deploy command issued), ``deploying``, ``deployed``, ``fault``, ``reset``, ``reset_refused``.
    """

    t_s: float
    kind: str
    cause: str | None
    detail: str = ""

    def as_dict(self) -> dict[str, Any]:
        """``{"t_s", "kind", "cause"}`` (the form replay compares)."""
        return {"t_s": self.t_s, "kind": self.kind, "cause": self.cause}


class SafetyStateMachine:
    """Latched deploy logic with stopper-motion supervision.

    Parameters
    ----------
    stopper_cfg
        The validated ``stopper`` section.
    """

    def __init__(self, stopper_cfg: Mapping[str, Any]) -> None:
        self.feedback = bool(stopper_cfg["feedback"])
        self.travel_ns = round(stopper_cfg["travel_time_s"] * 1e9)
        self.deploy_timeout_ns = round(stopper_cfg["deploy_timeout_s"] * 1e9)
        self.moving_fraction = float(stopper_cfg["moving_fraction"])
        self.deployed_fraction = float(stopper_cfg["deployed_fraction"])
        self.state = ARMED
        self.cause: str | None = None
        self.fault_cause: str | None = None
        self.deploy = False
        self.speed_down = False
        self.deploy_t_ns: int | None = None
        self.events: list[Event] = []
        self.stopper_position: float | None = None

    def _emit(self, t_ns: int, kind: str, cause: str | None, detail: str = "") -> None:
        self.events.append(Event(t_ns * 1e-9, kind, cause, detail))

    def trigger(self, t_ns: int, cause: str, reaction: str = "deploy", detail: str = "") -> None:
        """A trigger condition ``cause`` became true at ``t_ns``; react with ``deploy`` or ``fault``."""
        self._emit(t_ns, "trigger", cause, detail)
        if reaction == "deploy" and not self.deploy:
            self.deploy = True
            self.speed_down = True
            self.deploy_t_ns = t_ns
            if self.state in (ARMED, FAULT):  # a deploy after a fault-only reaction is supervised too
                self.state = TRIGGERED
                self.cause = cause
            self._emit(t_ns, "deploy", cause, detail)
            if not self.feedback and self.state == TRIGGERED:
                self.state = DEPLOYING
                self._emit(t_ns, DEPLOYING, self.cause)
        elif reaction == "fault" and self.state == ARMED:
            self.state = FAULT
            self.cause = cause
            self.fault_cause = cause
            self.speed_down = True
            self._emit(t_ns, FAULT, cause, detail)

    def update(self, t_ns: int, stopper_position: float | None) -> None:
        """Advance with the stopper position feedback (``None``: no new feedback)."""
        if stopper_position is not None and stopper_position == stopper_position:
            self.stopper_position = stopper_position
        pos = self.stopper_position
        if self.state == TRIGGERED and pos is not None and pos >= self.moving_fraction:
            self.state = DEPLOYING
            self._emit(t_ns, DEPLOYING, self.cause)
        if self.state == DEPLOYING:
            if self.feedback:
                done = pos is not None and pos >= self.deployed_fraction
            else:
                done = self.deploy_t_ns is not None and t_ns - self.deploy_t_ns >= self.travel_ns
            if done:
                self.state = DEPLOYED
                self._emit(t_ns, DEPLOYED, self.cause)
                return
        if (
            self.state in (TRIGGERED, DEPLOYING)
            and self.deploy_t_ns is not None
            and t_ns - self.deploy_t_ns > self.deploy_timeout_ns
        ):
            self.state = FAULT
            self.fault_cause = "stopper_timeout"
            self._emit(
                t_ns,
                FAULT,
                "stopper_timeout",
                f"stopper position {pos if pos is not None else 'unknown'} after deploy timeout",
            )

    def reset(self, t_ns: int, holding: Sequence[str]) -> bool:
        """Explicit reset request. Returns ``True`` if accepted (back to ARMED, deploy released)."""
        if self.state in (TRIGGERED, DEPLOYING):
            self._emit(t_ns, "reset_refused", self.cause, "deploy in progress")
            return False
        if holding:
            self._emit(t_ns, "reset_refused", holding[0], "condition holds: " + ", ".join(holding))
            return False
        if self.state == ARMED and not self.deploy and not self.speed_down:
            return True
        self.state = ARMED
        self.cause = None
        self.fault_cause = None
        self.deploy = False
        self.speed_down = False
        self.deploy_t_ns = None
        self._emit(t_ns, "reset", None)
        return True
