"""ivntr bridge: performs skills on a robot (a simulated Spot, or Spot through bosdyn) for
``ivntr execute --robot fake|spot`` and reports observations, over ``ivntr.bridge/1``
(newline-delimited JSON on stdin/stdout; see ``bridge/README.md``).

All decisions (planning, safety limits, replanning) are made on the Rust side; this package
only executes, and keeps the robot safe on every exit path.
"""

from .protocol import PROTOCOL

__all__ = ["PROTOCOL"]
