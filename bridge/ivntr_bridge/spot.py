"""Spot through the Boston Dynamics SDK (``bosdyn-client`` 5.x), imported only here, lazily.

The fake robot needs nothing but the standard library, so ``bosdyn`` is imported inside
:meth:`SpotRobot.connect`; a missing SDK is the protocol error ``sdk_missing``.

Safety rules kept here (the session keeps the others):

* dry run (``live: false``): authenticate and time sync only: no lease, no power, and no
  robot command is ever built or sent (capture, an image request, is allowed);
* live: refuse with ``estopped`` before touching the lease when the robot is e-stopped;
  acquire the body lease, keep it alive (``LeaseKeepAlive(must_acquire=False,
  return_at_exit=True)``: the lease is already acquired, the keep-alive only retains it and
  returns it on shutdown), power on, stand;
* every robot command carries ``end_time_secs = time.time() + duration_s`` (the SDK turns
  it into robot time through time sync), so a command the bridge loses track of expires on
  the robot by itself; feedback is polled until done or that end time, then the robot is
  stopped and ``timeout`` answered;
* the safe stop (stop if moving, ``power_off(cut_immediately=False)``, return the lease)
  runs each step on its own and returns the lease in a ``finally``.

SDK exceptions are mapped to protocol codes by class name along the exception's MRO
(``InvalidLoginError`` -> ``auth``, ``ResourceAlreadyClaimedError``/``LeaseUseError`` ->
``lease``, ``RpcError`` and subclasses -> ``unreachable`` while connecting, ``connection``
afterwards, ...), which does not depend on which SDK module defines a class.
"""

from __future__ import annotations

import os
import threading
import time
from typing import Any, Callable, Mapping, TypeVar

from . import pose as pm
from . import protocol as P
from .backend import Backend
from .protocol import BridgeError
from .record import Recorder

T = TypeVar("T")

CLIENT_NAME = "ivntr-bridge"
ENV_USER = "BOSDYN_CLIENT_USERNAME"
ENV_PASSWORD = "BOSDYN_CLIENT_PASSWORD"

POWER_ON_TIMEOUT_S = 20.0
POWER_OFF_TIMEOUT_S = 20.0
STAND_TIMEOUT_S = 10.0
#: End time of the stop commands the bridge sends on its own (timeouts, safe stop).
STOP_DURATION_S = 2.0
#: Feedback polling period.
POLL_S = 0.1
#: The arm trajectory is given this share of ``duration_s``, so that its completion can
#: be seen in feedback before the command's end time.
ARM_TIME_FRACTION = 0.8

# Exception class names (matched along the MRO, most specific first) -> protocol code.
_AUTH = {
    "InvalidLoginError",
    "UnauthenticatedError",
    "InvalidTokenError",
    "InvalidAppTokenError",
    "InvalidApplicationTokenError",
    "ExpiredApplicationTokenError",
}
_LEASE = {
    "LeaseUseError",
    "LeaseResponseError",
    "ResourceAlreadyClaimedError",
    "RevokedLeaseError",
    "DisplacedLeaseError",
    "NotActiveLeaseError",
    "InvalidLeaseError",
    "NoSuchLease",
    "LeaseNotOwnedByWallet",
}
_ESTOP = {"EstoppedError"}
_POWER = {"PowerResponseError", "NotPoweredOnError", "BehaviorFaultError", "CommandTimedOutError"}
_RPC = {"RpcError"}


def _is_sdk_error(exc: BaseException) -> bool:
    return any(c.__module__.startswith("bosdyn") for c in type(exc).__mro__)


def classify(exc: BaseException, rpc_code: str) -> str | None:
    """The protocol code of an SDK exception, or None when it is not recognised by name."""
    for cls in type(exc).__mro__:
        name = cls.__name__
        if name in _AUTH:
            return "auth"
        if name in _LEASE:
            return "lease"
        if name in _ESTOP:
            return "estopped"
        if name in _POWER:
            return "power"
        if name in _RPC:
            return rpc_code
    return None


def _se3_to_pose(p: Any) -> pm.Pose:
    """A bosdyn ``math_helpers.SE3Pose`` as a protocol pose."""
    return [
        float(p.x), float(p.y), float(p.z),
        float(p.rot.w), float(p.rot.x), float(p.rot.y), float(p.rot.z),
    ]


class SpotRobot(Backend):
    """Spot, driven through bosdyn."""

    robot = "spot"

    def __init__(self, config: Mapping[str, Any], recorder: Recorder) -> None:
        P.check_fields(config, ("host", "connect_timeout_s", "frame", "map_from_frame"), "spot config")
        self._host = P.as_str(P.require(config, "host", "spot config"), "config.host")
        self._connect_timeout = P.as_float(
            config.get("connect_timeout_s", 5.0), "config.connect_timeout_s", lo=0.0
        )
        if self._connect_timeout <= 0.0:
            raise P.bad("config.connect_timeout_s: must be positive")
        frame = config.get("frame", "vision")
        if frame not in ("vision", "odom"):
            raise P.bad(f"config.frame: {frame!r} is not \"vision\" or \"odom\"")
        self._frame_kind: str = frame
        self._map_from_frame = P.as_pose(config.get("map_from_frame", pm.identity()), "config.map_from_frame")
        self._frame_from_map = pm.inverse(self._map_from_frame)
        self._rec = recorder

        self._bd: dict[str, Any] = {}  # the imported SDK pieces
        self._robot: Any = None
        self._state_client: Any = None
        self._command_client: Any = None
        self._lease_client: Any = None
        self._lease: Any = None
        self._keepalive: Any = None
        self._image_client: Any = None
        self._live = False
        self._power_requested = False
        self._moving = False
        self._safe_stopped = False

        self._held: str | None = None
        self._held_in_hand: pm.Pose | None = None
        self._released: dict[str, pm.Pose] = {}

    # ------------------------------------------------------------------ SDK access

    def _import_sdk(self) -> None:
        try:
            import bosdyn.client
            from bosdyn.api import arm_command_pb2, basic_command_pb2, gripper_command_pb2
            from bosdyn.client import frame_helpers
            from bosdyn.client.image import ImageClient
            from bosdyn.client.lease import LeaseClient, LeaseKeepAlive
            from bosdyn.client.robot_command import (
                RobotCommandBuilder,
                RobotCommandClient,
                blocking_stand,
            )
            from bosdyn.client.robot_state import RobotStateClient
        except ImportError as e:
            raise BridgeError(
                "sdk_missing",
                f"the Boston Dynamics SDK is not importable ({e}); "
                "install it with `pip install bosdyn-client`",
            ) from None
        self._bd = {
            "client": bosdyn.client,
            "frames": frame_helpers,
            "ImageClient": ImageClient,
            "LeaseClient": LeaseClient,
            "LeaseKeepAlive": LeaseKeepAlive,
            "Builder": RobotCommandBuilder,
            "RobotCommandClient": RobotCommandClient,
            "blocking_stand": blocking_stand,
            "RobotStateClient": RobotStateClient,
            "basic": basic_command_pb2,
            "arm": arm_command_pb2,
            "gripper": gripper_command_pb2,
        }

    def _sdk(self, fn: Callable[[], T], default: str, rpc_code: str = "connection", what: str = "") -> T:
        """Run an SDK call, turning its exceptions into :class:`BridgeError`.

        ``default`` is the code of an SDK error not recognised by name. Non-SDK exceptions
        (bugs) pass through, to be answered ``internal``.
        """
        try:
            return fn()
        except BridgeError:
            raise
        except Exception as e:
            if not _is_sdk_error(e):
                raise
            code = classify(e, rpc_code) or default
            if code in ("power", "internal") and self._estopped_now():
                code = "estopped"
            raise BridgeError(code, f"{what or 'robot call'}: {type(e).__name__}: {e}") from None

    def _estopped_now(self) -> bool:
        if self._robot is None:
            return False
        try:
            return bool(self._robot.is_estopped(timeout=self._connect_timeout))
        except Exception:
            return False

    def _with_deadline(self, fn: Callable[[], T], what: str) -> T:
        """Run a connecting call on a helper thread, giving up after connect_timeout_s.

        The SDK is also given the timeout; the thread makes sure an unreachable host answers
        ``unreachable`` promptly even where an SDK call does not honour it.
        """
        box: dict[str, Any] = {}

        def target() -> None:
            try:
                box["value"] = fn()
            except BaseException as e:  # handed to the caller's thread
                box["error"] = e

        t = threading.Thread(target=target, name=f"ivntr-{what}", daemon=True)
        t.start()
        t.join(self._connect_timeout + 0.5)
        if t.is_alive():
            raise BridgeError(
                "unreachable", f"{what}: no answer from {self._host} within {self._connect_timeout} s"
            )
        if "error" in box:
            raise box["error"]
        return box.get("value")  # type: ignore[return-value]

    # ------------------------------------------------------------------ lifecycle

    def connect(self, live: bool) -> None:
        self._import_sdk()
        user = os.environ.get(ENV_USER)
        password = os.environ.get(ENV_PASSWORD)
        if not user or not password:
            raise BridgeError("auth", f"set {ENV_USER} and {ENV_PASSWORD} to log in to Spot")
        bd = self._bd
        t = self._connect_timeout

        sdk = self._sdk(lambda: bd["client"].create_standard_sdk(CLIENT_NAME), "internal", what="create sdk")
        robot = self._sdk(lambda: sdk.create_robot(self._host), "unreachable", "unreachable", "create robot")
        self._robot = robot
        self._rec.record("authenticate")
        self._sdk(
            lambda: self._with_deadline(lambda: robot.authenticate(user, password, timeout=t), "authenticate"),
            "auth", "unreachable", "authenticate",
        )
        self._rec.record("time_sync")
        self._sdk(
            lambda: self._with_deadline(lambda: robot.time_sync.wait_for_sync(timeout_sec=t), "time sync"),
            "unreachable", "unreachable", "time sync",
        )
        self._state_client = self._sdk(
            lambda: robot.ensure_client(bd["RobotStateClient"].default_service_name),
            "unreachable", "unreachable", "robot state client",
        )
        if not live:
            return

        estopped = self._sdk(lambda: robot.is_estopped(timeout=t), "unreachable", "unreachable", "e-stop check")
        if estopped:
            raise BridgeError("estopped", "the robot is e-stopped: release the e-stop, then start again")
        self._lease_client = self._sdk(
            lambda: robot.ensure_client(bd["LeaseClient"].default_service_name), "lease", "unreachable", "lease client"
        )
        self._rec.record("acquire_lease")
        self._lease = self._sdk(self._lease_client.acquire, "lease", "unreachable", "acquire the body lease")
        self._keepalive = self._sdk(
            lambda: bd["LeaseKeepAlive"](self._lease_client, must_acquire=False, return_at_exit=True),
            "lease", "unreachable", "lease keep-alive",
        )
        self._command_client = self._sdk(
            lambda: robot.ensure_client(bd["RobotCommandClient"].default_service_name),
            "unreachable", "unreachable", "robot command client",
        )
        self._live = True
        self._rec.record("power_on")
        self._power_requested = True
        self._sdk(lambda: robot.power_on(timeout_sec=POWER_ON_TIMEOUT_S), "power", "unreachable", "power on")
        self._rec.record("stand")
        self._moving = True
        self._sdk(
            lambda: bd["blocking_stand"](self._command_client, timeout_sec=STAND_TIMEOUT_S),
            "power", "unreachable", "stand",
        )
        self._moving = False

    def safe_stop(self) -> None:
        if self._safe_stopped:
            return
        self._safe_stopped = True
        try:
            if self._moving and self._command_client is not None:
                self._send_stop(quiet=True)
            if self._power_requested and self._robot is not None:
                try:
                    self._robot.power_off(cut_immediately=False, timeout_sec=POWER_OFF_TIMEOUT_S)
                    self._rec.record("power_off", ok=True)
                    self._power_requested = False
                except Exception as e:
                    self._rec.record("power_off", ok=False, error=f"{type(e).__name__}: {e}")
        finally:
            self._return_lease()

    def _return_lease(self) -> None:
        if self._lease is None and self._keepalive is None:
            return
        keepalive_down = False
        try:
            if self._keepalive is not None:
                try:
                    self._keepalive.shutdown()  # return_at_exit=True: returns the lease too
                    keepalive_down = True
                except Exception:
                    pass
            if self._lease is not None:
                try:
                    self._lease_client.return_lease(self._lease)
                    self._rec.record("return_lease", ok=True)
                except Exception as e:
                    if keepalive_down:
                        # Already returned by the keep-alive's shutdown.
                        self._rec.record("return_lease", ok=True, by="keepalive")
                    else:
                        self._rec.record("return_lease", ok=False, error=f"{type(e).__name__}: {e}")
            else:
                self._rec.record("return_lease", ok=keepalive_down, by="keepalive")
        finally:
            self._lease = None
            self._keepalive = None

    # ------------------------------------------------------------------ observe

    def _state(self) -> Any:
        return self._sdk(self._state_client.get_robot_state, "connection", what="robot state")

    def _poses(self, state: Any) -> tuple[pm.Pose, pm.Pose]:
        frames = self._bd["frames"]
        frame = frames.VISION_FRAME_NAME if self._frame_kind == "vision" else frames.ODOM_FRAME_NAME
        snapshot = state.kinematic_state.transforms_snapshot
        body = frames.get_a_tform_b(snapshot, frame, frames.BODY_FRAME_NAME)
        hand = frames.get_a_tform_b(snapshot, frame, frames.HAND_FRAME_NAME)
        if body is None or hand is None:
            raise BridgeError("internal", f"the robot state has no {frame}->body/hand transform")
        return (
            pm.compose(self._map_from_frame, _se3_to_pose(body)),
            pm.compose(self._map_from_frame, _se3_to_pose(hand)),
        )

    def _faults_recorded(self, fn: Callable[[], T]) -> T:
        """Record a fault (``{"call": "fault", "kind": <code>}``) before answering it."""
        try:
            return fn()
        except BridgeError as e:
            if e.code in P.FAULT_CODES:
                self._rec.record("fault", kind=e.code)
            raise

    def observe(self) -> dict[str, Any]:
        return self._faults_recorded(self._observe)

    def _observe(self) -> dict[str, Any]:
        state = self._state()
        body, hand = self._poses(state)
        manip = state.manipulator_state
        gripper = min(1.0, max(0.0, float(manip.gripper_open_percentage) / 100.0))
        holding = bool(manip.is_gripper_holding_item)
        held = self._held if holding else None
        objects = {name: list(p) for name, p in self._released.items()}
        if held is not None and self._held_in_hand is not None:
            objects[held] = pm.compose(hand, self._held_in_hand)
        return {"body": body, "hand": hand, "gripper": gripper, "held": held, "objects": objects}

    # ------------------------------------------------------------------ commands

    def _send_stop(self, quiet: bool) -> None:
        self._rec.record("stop")
        cmd = self._bd["Builder"].stop_command()
        end = time.time() + STOP_DURATION_S
        try:
            self._sdk(lambda: self._command_client.robot_command(cmd, end_time_secs=end), "internal", what="stop")
            self._moving = False
        except BridgeError:
            if not quiet:
                raise

    def stop(self, duration_s: float) -> None:
        self._faults_recorded(lambda: self._stop(duration_s))

    def _stop(self, duration_s: float) -> None:
        if self._command_client is None:
            return
        self._rec.record("stop")
        cmd = self._bd["Builder"].stop_command()
        end = time.time() + duration_s
        self._sdk(lambda: self._command_client.robot_command(cmd, end_time_secs=end), "internal", what="stop")
        self._moving = False

    def _run(
        self,
        cmd: Any,
        end: float,
        done: Callable[[Any], bool],
        skill: str,
        record: dict[str, Any],
    ) -> None:
        """Send ``cmd`` with end time ``end`` and poll feedback until ``done`` or ``end``."""
        self._rec.record("command", skill=skill, **record)
        self._moving = True
        client = self._command_client
        cmd_id = self._sdk(lambda: client.robot_command(cmd, end_time_secs=end), "internal", what=skill)
        while True:
            fb = self._sdk(lambda: client.robot_command_feedback(cmd_id), "internal", what=f"{skill} feedback")
            if done(fb):
                break
            now = time.time()
            if now >= end:
                self._send_stop(quiet=True)
                raise BridgeError("timeout", f"{skill} did not finish within {record['duration_s']} s; robot stopped")
            time.sleep(min(POLL_S, max(0.0, end - now)))
        self._moving = False

    def _done_se2(self, fb: Any) -> bool:
        status = fb.feedback.synchronized_feedback.mobility_command_feedback.se2_trajectory_feedback.status
        return status == self._bd["basic"].SE2TrajectoryCommand.Feedback.STATUS_AT_GOAL

    def _done_arm(self, fb: Any) -> bool:
        status = fb.feedback.synchronized_feedback.arm_command_feedback.arm_cartesian_feedback.status
        return status == self._bd["arm"].ArmCartesianCommand.Feedback.STATUS_TRAJECTORY_COMPLETE

    def _done_stow(self, fb: Any) -> bool:
        status = fb.feedback.synchronized_feedback.arm_command_feedback.named_arm_position_feedback.status
        return status == self._bd["arm"].NamedArmPositionsCommand.Feedback.STATUS_COMPLETE

    def _done_claw(self, fb: Any) -> bool:
        status = fb.feedback.synchronized_feedback.gripper_command_feedback.claw_gripper_feedback.status
        f = self._bd["gripper"].ClawGripperCommand.Feedback
        return status in (f.STATUS_AT_GOAL, f.STATUS_APPLYING_FORCE)

    def _claw(self, fraction: float, end: float, skill: str, record: dict[str, Any]) -> None:
        cmd = self._bd["Builder"].claw_gripper_open_fraction_command(fraction)
        self._run(cmd, end, self._done_claw, skill, record)

    def command(
        self, index: int, skill: str, duration_s: float, args: dict[str, Any]
    ) -> dict[str, Any]:
        return self._faults_recorded(lambda: self._command(skill, duration_s, args))

    def _command(self, skill: str, duration_s: float, args: dict[str, Any]) -> dict[str, Any]:
        end = time.time() + duration_s
        rec = {"duration_s": duration_s, **args}
        builder = self._bd["Builder"]
        frames = self._bd["frames"]
        if skill == "capture":
            if self._image_client is None:
                self._image_client = self._sdk(
                    lambda: self._robot.ensure_client(self._bd["ImageClient"].default_service_name),
                    "connection", what="image client",
                )
            self._rec.record("capture", object=args["object"])
            self._sdk(
                lambda: self._image_client.get_image_from_sources(["hand_color_image"], timeout=duration_s),
                "connection", what="capture",
            )
            return {}
        if self._command_client is None:  # the session refuses motion in a dry run; never send
            raise BridgeError("not_live", f"`{skill}` refused: no lease is held")
        if skill == "navigate":
            goal = pm.compose(self._frame_from_map, args["pose"])
            frame = frames.VISION_FRAME_NAME if self._frame_kind == "vision" else frames.ODOM_FRAME_NAME
            cmd = builder.synchro_se2_trajectory_point_command(
                goal_x=goal[0], goal_y=goal[1], goal_heading=pm.yaw(goal), frame_name=frame
            )
            self._run(cmd, end, self._done_se2, skill, rec)
        elif skill == "move_hand":
            x, y, z, qw, qx, qy, qz = args["pose"]
            cmd = builder.arm_pose_command(
                x, y, z, qw, qx, qy, qz, frames.GRAV_ALIGNED_BODY_FRAME_NAME, duration_s * ARM_TIME_FRACTION
            )
            self._run(cmd, end, self._done_arm, skill, rec)
        elif skill == "stow":
            self._run(builder.arm_stow_command(), end, self._done_stow, skill, rec)
        elif skill == "gripper":
            self._claw(args["open"], end, skill, rec)
            if args["open"] > 0.0 and self._held is not None:
                state = self._state()
                if not state.manipulator_state.is_gripper_holding_item:
                    self._held, self._held_in_hand = None, None  # it fell out; where is unknown
        elif skill == "grasp":
            name = args["object"]
            if self._held is not None:
                raise P.bad(f"grasp: already holding {self._held!r}")
            self._claw(0.0, end, skill, rec)
            if bool(self._state().manipulator_state.is_gripper_holding_item):
                self._held, self._held_in_hand = name, list(args["object_in_hand"])
                self._released.pop(name, None)
                return {"grasped": True}
            self._claw(1.0, end, "gripper", {"duration_s": duration_s, "open": 1.0})
            return {"grasped": False}
        elif skill == "release":
            name = args["object"]
            if name != self._held:
                raise P.bad(f"release: {name!r} is not held (held: {self._held!r})")
            self._claw(1.0, end, skill, rec)
            body, _hand = self._poses(self._state())
            self._released[name] = pm.compose(body, args["object_in_body"])
            self._held, self._held_in_hand = None, None
        else:  # pragma: no cover - protocol validation knows every skill
            raise P.bad(f"unknown skill {skill!r}")
        return {}
