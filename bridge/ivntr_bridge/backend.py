"""What a robot backend (the fake, or Spot through bosdyn) must provide to the session.

The session owns the protocol rules (hello first, faulted state, dry run, exit paths); a
backend only performs validated skills and keeps its own robot-side state. Splitting it this
way means the safety rules are written once and hold for the fake and the real robot alike,
so the fake's tests exercise the same session code that drives Spot.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any


class Backend(ABC):
    """A robot behind the bridge."""

    #: ``"fake"`` or ``"spot"``.
    robot: str

    @abstractmethod
    def connect(self, live: bool) -> None:
        """The ``hello`` lifecycle: connect, authenticate, time sync; when live also lease,
        power on and stand. Raises :class:`~ivntr_bridge.protocol.BridgeError`. On failure
        the session calls :meth:`safe_stop` at once, so partial steps are undone."""

    @abstractmethod
    def observe(self) -> dict[str, Any]:
        """``{"body", "hand", "gripper", "held", "objects"}``, poses in the map frame."""

    @abstractmethod
    def command(
        self, index: int, skill: str, duration_s: float, args: dict[str, Any]
    ) -> dict[str, Any]:
        """Perform a validated skill other than ``stop`` within ``duration_s``; return the
        response's extra fields. ``index`` is the 0-based count of command requests (stop
        excluded), for injected faults. The session has already refused it when faulted or
        (for motion skills) not live."""

    @abstractmethod
    def stop(self, duration_s: float) -> None:
        """Stop moving now (also after a fault). Called only in a live session."""

    @abstractmethod
    def safe_stop(self) -> None:
        """Make the robot safe: stop if moving, power off if powered, return the lease if
        held. Idempotent; must not raise; must return the lease even if earlier steps
        fail."""
