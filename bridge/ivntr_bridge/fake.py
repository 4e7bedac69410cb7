"""A simulated Spot behind the same protocol, for tests and for ``ivntr execute --robot fake``.

It exists so the Rust side's closed loop, its fault handling and its exit paths can be
tested end to end without a robot: the fake drifts like imperfect odometry (so errors
accumulate unless the Rust side replans from observations), injects the faults a real robot
has (link drop, lease revoked, e-stop, a hung command, a bridge crash, a failed grasp), and
records every robot-side call so tests can check that nothing moved after a fault and that
the lease was returned on every exit path.

Map frame = world frame. Poses are ``[x, y, z, qw, qx, qy, qz]``.
"""

from __future__ import annotations

import math
import os
import random
import time
from typing import Any, Mapping

from . import pose as pm
from . import protocol as P
from .backend import Backend
from .protocol import BridgeError
from .record import Recorder

FAULT_KINDS = ("drop", "lease_lost", "estop", "timeout", "grasp_fail", "crash")

#: Where the hand is, in the body frame, when the world gives no hand (the arm stowed).
DEFAULT_HAND_IN_BODY: tuple[float, ...] = (0.55, 0.0, 0.25, 1.0, 0.0, 0.0, 0.0)

#: Exit status of the ``crash`` fault.
CRASH_STATUS = 70


class FakeRobot(Backend):
    """The simulated robot: a world, a drifting body, a precise arm, injected faults."""

    robot = "fake"

    def __init__(self, config: Mapping[str, Any], recorder: Recorder) -> None:
        P.check_fields(config, ("seed", "drift_m", "drift_deg", "faults", "world"), "fake config")
        self._rec = recorder
        seed = P.as_int(config.get("seed", 0), "config.seed")
        self._rng = random.Random(seed)
        self._drift_m = P.as_float(config.get("drift_m", 0.0), "config.drift_m", lo=0.0)
        self._drift_deg = P.as_float(config.get("drift_deg", 0.0), "config.drift_deg", lo=0.0)
        self._faults: list[tuple[str, int]] = []
        faults = config.get("faults", [])
        if not isinstance(faults, list):
            raise P.bad("config.faults: expected an array of {kind, at}")
        for i, f in enumerate(faults):
            if not isinstance(f, dict):
                raise P.bad(f"config.faults[{i}]: expected an object {{kind, at}}")
            P.check_fields(f, ("kind", "at"), f"config.faults[{i}]")
            kind = P.require(f, "kind", f"config.faults[{i}]")
            if kind not in FAULT_KINDS:
                raise P.bad(f"config.faults[{i}].kind: {kind!r} is not one of {', '.join(FAULT_KINDS)}")
            at = P.as_int(P.require(f, "at", f"config.faults[{i}]"), f"config.faults[{i}].at", lo=0)
            self._faults.append((kind, at))

        world = config.get("world", {})
        if not isinstance(world, dict):
            raise P.bad("config.world: expected an object")
        P.check_fields(world, ("body", "hand", "gripper", "objects"), "config.world")
        self.body = P.as_pose(world.get("body", pm.identity()), "world.body")
        if "hand" in world:
            self.hand = P.as_pose(world["hand"], "world.hand")
        else:
            self.hand = pm.compose(self.body, DEFAULT_HAND_IN_BODY)
        self.gripper = P.as_float(world.get("gripper", 0.0), "world.gripper", 0.0, 1.0)
        objects = world.get("objects", {})
        if not isinstance(objects, dict):
            raise P.bad("world.objects: expected an object {name: pose}")
        self.objects: dict[str, pm.Pose] = {
            str(name): P.as_pose(p, f"world.objects.{name}") for name, p in objects.items()
        }
        self.held: str | None = None
        self._held_in_hand: pm.Pose | None = None

        self._lease = False
        self._lease_lost = False
        self._powered = False
        self._moving = False
        self._safe_stopped = False

    # ------------------------------------------------------------------ lifecycle

    def connect(self, live: bool) -> None:
        self._rec.record("authenticate")
        self._rec.record("time_sync")
        if not live:
            return
        self._rec.record("acquire_lease")
        self._lease = True
        self._rec.record("power_on")
        self._powered = True
        self._rec.record("stand")

    def safe_stop(self) -> None:
        if self._safe_stopped:
            return
        self._safe_stopped = True
        try:
            if self._moving:
                self._rec.record("stop")
                self._moving = False
            if self._powered:
                if self._lease_lost:
                    # Without the lease the robot takes no power command; recorded as tried.
                    self._rec.record("power_off", ok=False, error="lease lost")
                else:
                    self._rec.record("power_off", ok=True)
                    self._powered = False
        finally:
            if self._lease:
                if self._lease_lost:
                    self._rec.record("return_lease", ok=False, error="lease lost")
                else:
                    self._rec.record("return_lease", ok=True)
                self._lease = False

    # ------------------------------------------------------------------ observe

    def observe(self) -> dict[str, Any]:
        return {
            "body": list(self.body),
            "hand": list(self.hand),
            "gripper": self.gripper,
            "held": self.held,
            "objects": {name: list(p) for name, p in self.objects.items()},
        }

    # ------------------------------------------------------------------ commands

    def stop(self, duration_s: float) -> None:
        self._rec.record("stop")
        self._moving = False

    def command(
        self, index: int, skill: str, duration_s: float, args: dict[str, Any]
    ) -> dict[str, Any]:
        self._strike(index)
        if skill == "capture":
            self._rec.record("capture", object=args["object"])
            return {}
        # Refuse what the robot could not do before anything is recorded as sent.
        if skill == "grasp":
            name = args["object"]
            if name not in self.objects:
                raise P.bad(f"grasp: no object {name!r} in the world")
            if self.held is not None:
                raise P.bad(f"grasp: already holding {self.held!r}")
        if skill == "release" and args["object"] != self.held:
            raise P.bad(f"release: {args['object']!r} is not held (held: {self.held!r})")

        self._rec.record("command", skill=skill, duration_s=duration_s, **args)
        if skill == "navigate":
            self._navigate(args["pose"])
        elif skill in ("move_hand", "stow"):
            self.hand = pm.compose(self.body, args["pose"])
            self._follow()
        elif skill == "gripper":
            opening = args["open"] > self.gripper
            self.gripper = args["open"]
            if opening and self.held is not None:
                # The object falls out where it is: detached at its current pose.
                self.held, self._held_in_hand = None, None
        elif skill == "grasp":
            return {"grasped": self._grasp(index, args["object"], args["object_in_hand"])}
        elif skill == "release":
            name = args["object"]
            self.objects[name] = pm.compose(self.body, args["object_in_body"])
            self.held, self._held_in_hand = None, None
            self.gripper = 1.0
        return {}

    def _strike(self, index: int) -> None:
        """Inject the first fault scheduled at exactly this command index (grasp_fail aside)."""
        for kind, at in self._faults:
            if at != index or kind == "grasp_fail":
                continue
            self._rec.record("fault", kind=kind, at=at)
            if kind == "drop":
                raise BridgeError("connection", "fake: the link to the robot dropped")
            if kind == "lease_lost":
                self._lease_lost = True
                raise BridgeError("lease", "fake: the body lease was revoked (taken by another client)")
            if kind == "estop":
                if self._powered:
                    self._powered = False
                    self._rec.record("power_off", ok=True, cause="estop")
                raise BridgeError("estopped", "fake: the robot was e-stopped; motor power is cut")
            if kind == "timeout":
                self._moving = True  # the command hangs in flight; a signal's safe stop stops it
                while True:
                    time.sleep(3600)
            if kind == "crash":
                os._exit(CRASH_STATUS)

    def _navigate(self, target: pm.Pose) -> None:
        """Land at ``target`` shifted by drift_m in a random direction, turned by ±drift_deg."""
        direction = self._rng.random() * 2.0 * math.pi
        turn = math.radians(self._rng.uniform(-self._drift_deg, self._drift_deg))
        hand_in_body = pm.compose(pm.inverse(self.body), self.hand)
        landed = list(target)
        landed[0] += self._drift_m * math.cos(direction)
        landed[1] += self._drift_m * math.sin(direction)
        self.body = pm.rotate_about_z(landed, turn)
        self.hand = pm.compose(self.body, hand_in_body)
        self._follow()

    def _follow(self) -> None:
        """The held object rides rigidly in the hand."""
        if self.held is not None and self._held_in_hand is not None:
            self.objects[self.held] = pm.compose(self.hand, self._held_in_hand)

    def _grasp(self, index: int, name: str, object_in_hand: pm.Pose) -> bool:
        for i, (kind, at) in enumerate(self._faults):
            if kind == "grasp_fail" and at <= index:
                del self._faults[i]  # the first grasp at or after `at` fails, once
                self._rec.record("fault", kind=kind, at=at)
                self.gripper = 1.0  # closed on nothing; re-opened
                return False
        self.gripper = 0.0
        self.held, self._held_in_hand = name, list(object_in_hand)
        self._follow()
        return True
