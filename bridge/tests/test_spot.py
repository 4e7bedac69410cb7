"""The Spot backend against a mocked bosdyn SDK (no network, bosdyn not installed).

The fixture injects fake ``bosdyn`` modules into ``sys.modules`` (``unittest.mock.patch.dict``);
every SDK call lands in one ordered list, so tests can check the lifecycle order, that
every command carries an end time, that a dry run sends nothing, and that every exit path
powers off safely and returns the lease.
"""

from __future__ import annotations

import math
import sys
import time
import types
from typing import Any
from unittest import mock

import pytest

from conftest import cmd, hello, no_motion_after_fault, run_session

from ivntr_bridge import pose as pm

IDENT = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]

# Status values of the mocked protobuf enums.
SE2_AT_GOAL, SE2_GOING = 1, 2
ARM_COMPLETE, ARM_IN_PROGRESS = 1, 2
STOW_COMPLETE, STOW_IN_PROGRESS = 1, 2
CLAW_AT_GOAL, CLAW_FORCE, CLAW_IN_PROGRESS = 2, 3, 1


def _exc(name: str, base: type, module: str) -> type:
    return type(name, (base,), {"__module__": module})


class SDK:
    """A recording stand-in for the parts of bosdyn the bridge uses."""

    def __init__(self) -> None:
        self.calls: list[tuple[str, tuple, dict]] = []
        self.estopped = False
        self.holding_after_close = True
        self.holding = False
        self.feedback_done = True
        self.gripper_pct = 0.0
        self.raise_on: dict[str, BaseException] = {}
        self.hang_on: set[str] = set()
        self.body_in_frame = [1.0, 2.0, 0.5, 1.0, 0.0, 0.0, 0.0]
        self.hand_in_frame = [1.6, 2.0, 0.8, 1.0, 0.0, 0.0, 0.0]
        self._next_id = 0
        self.modules = self._build()

    # -- recording
    def call(self, name: str, *args: Any, **kwargs: Any) -> None:
        self.calls.append((name, args, kwargs))
        if name in self.hang_on:
            time.sleep(30)
        if name in self.raise_on:
            raise self.raise_on[name]

    def names(self) -> list[str]:
        return [c[0] for c in self.calls]

    def find(self, name: str) -> list[tuple[str, tuple, dict]]:
        return [c for c in self.calls if c[0] == name]

    # -- modules
    def _build(self) -> dict[str, types.ModuleType]:
        sdk = self
        m = {n: types.ModuleType(n) for n in (
            "bosdyn", "bosdyn.api", "bosdyn.api.basic_command_pb2", "bosdyn.api.arm_command_pb2",
            "bosdyn.api.gripper_command_pb2", "bosdyn.client", "bosdyn.client.exceptions",
            "bosdyn.client.auth", "bosdyn.client.lease", "bosdyn.client.robot_command",
            "bosdyn.client.robot_state", "bosdyn.client.frame_helpers", "bosdyn.client.image",
        )}
        for name, mod in m.items():
            if "." in name:
                parent, child = name.rsplit(".", 1)
                setattr(m[parent], child, mod)

        ex = m["bosdyn.client.exceptions"]
        ex.Error = _exc("Error", Exception, ex.__name__)
        ex.ResponseError = _exc("ResponseError", ex.Error, ex.__name__)
        ex.RpcError = _exc("RpcError", ex.Error, ex.__name__)
        for n in ("UnableToConnectToRobotError", "TimedOutError", "ProxyConnectionError", "UnauthenticatedError"):
            setattr(ex, n, _exc(n, ex.RpcError, ex.__name__))
        ex.LeaseUseError = _exc("LeaseUseError", ex.ResponseError, ex.__name__)
        m["bosdyn.client.auth"].InvalidLoginError = _exc("InvalidLoginError", ex.ResponseError, "bosdyn.client.auth")
        lease = m["bosdyn.client.lease"]
        lease.ResourceAlreadyClaimedError = _exc("ResourceAlreadyClaimedError", ex.ResponseError, lease.__name__)
        rc = m["bosdyn.client.robot_command"]
        rc.NotPoweredOnError = _exc("NotPoweredOnError", ex.ResponseError, rc.__name__)
        self.ex = ex
        self.lease_mod = lease

        m["bosdyn.api.basic_command_pb2"].SE2TrajectoryCommand = types.SimpleNamespace(
            Feedback=types.SimpleNamespace(STATUS_AT_GOAL=SE2_AT_GOAL, STATUS_GOING_TO_GOAL=SE2_GOING))
        m["bosdyn.api.arm_command_pb2"].ArmCartesianCommand = types.SimpleNamespace(
            Feedback=types.SimpleNamespace(STATUS_TRAJECTORY_COMPLETE=ARM_COMPLETE))
        m["bosdyn.api.arm_command_pb2"].NamedArmPositionsCommand = types.SimpleNamespace(
            Feedback=types.SimpleNamespace(STATUS_COMPLETE=STOW_COMPLETE))
        m["bosdyn.api.gripper_command_pb2"].ClawGripperCommand = types.SimpleNamespace(
            Feedback=types.SimpleNamespace(STATUS_AT_GOAL=CLAW_AT_GOAL, STATUS_APPLYING_FORCE=CLAW_FORCE))

        fh = m["bosdyn.client.frame_helpers"]
        fh.VISION_FRAME_NAME, fh.ODOM_FRAME_NAME = "vision", "odom"
        fh.BODY_FRAME_NAME, fh.HAND_FRAME_NAME = "body", "hand"
        fh.GRAV_ALIGNED_BODY_FRAME_NAME = "flat_body"

        def se3(p):
            return types.SimpleNamespace(x=p[0], y=p[1], z=p[2],
                                         rot=types.SimpleNamespace(w=p[3], x=p[4], y=p[5], z=p[6]))

        def get_a_tform_b(snapshot, a, b):
            sdk.call("get_a_tform_b", a, b)
            return se3(sdk.body_in_frame if b == "body" else sdk.hand_in_frame)

        fh.get_a_tform_b = get_a_tform_b

        class LeaseClient:
            default_service_name = "lease"

            def acquire(self):
                sdk.call("lease.acquire")
                return "LEASE"

            def return_lease(self, lease):
                sdk.call("lease.return_lease", lease)

        class LeaseKeepAlive:
            def __init__(self, lease_client, must_acquire=False, return_at_exit=False):
                sdk.call("LeaseKeepAlive", lease_client, must_acquire=must_acquire, return_at_exit=return_at_exit)

            def shutdown(self):
                sdk.call("keepalive.shutdown")

        lease.LeaseClient, lease.LeaseKeepAlive = LeaseClient, LeaseKeepAlive

        class Builder:
            @staticmethod
            def synchro_se2_trajectory_point_command(goal_x, goal_y, goal_heading, frame_name, **kw):
                return ("se2", dict(goal_x=goal_x, goal_y=goal_y, goal_heading=goal_heading, frame_name=frame_name))

            @staticmethod
            def arm_pose_command(x, y, z, qw, qx, qy, qz, frame_name, seconds=5):
                return ("arm_pose", dict(pose=[x, y, z, qw, qx, qy, qz], frame_name=frame_name, seconds=seconds))

            @staticmethod
            def arm_stow_command():
                return ("stow", {})

            @staticmethod
            def claw_gripper_open_fraction_command(open_fraction):
                return ("claw", dict(open=open_fraction))

            @staticmethod
            def stop_command():
                return ("stop", {})

        class RobotCommandClient:
            default_service_name = "robot-command"

            def robot_command(self, command, end_time_secs=None, **kw):
                sdk.call("robot_command", command, end_time_secs=end_time_secs, **kw)
                if command[0] == "claw":
                    sdk.gripper_pct = 100.0 * command[1]["open"]
                    sdk.holding = command[1]["open"] == 0.0 and sdk.holding_after_close
                sdk._next_id += 1
                return sdk._next_id

            def robot_command_feedback(self, cmd_id):
                sdk.call("robot_command_feedback", cmd_id)
                done = sdk.feedback_done
                sync = types.SimpleNamespace(
                    mobility_command_feedback=types.SimpleNamespace(
                        se2_trajectory_feedback=types.SimpleNamespace(status=SE2_AT_GOAL if done else SE2_GOING)),
                    arm_command_feedback=types.SimpleNamespace(
                        arm_cartesian_feedback=types.SimpleNamespace(status=ARM_COMPLETE if done else ARM_IN_PROGRESS),
                        named_arm_position_feedback=types.SimpleNamespace(
                            status=STOW_COMPLETE if done else STOW_IN_PROGRESS)),
                    gripper_command_feedback=types.SimpleNamespace(
                        claw_gripper_feedback=types.SimpleNamespace(
                            status=(CLAW_FORCE if sdk.holding else CLAW_AT_GOAL) if done else CLAW_IN_PROGRESS)),
                )
                return types.SimpleNamespace(feedback=types.SimpleNamespace(synchronized_feedback=sync))

        def blocking_stand(command_client, timeout_sec=10):
            sdk.call("blocking_stand", timeout_sec=timeout_sec)

        rc.RobotCommandBuilder, rc.RobotCommandClient, rc.blocking_stand = Builder, RobotCommandClient, blocking_stand

        class RobotStateClient:
            default_service_name = "robot-state"

            def get_robot_state(self):
                sdk.call("get_robot_state")
                return types.SimpleNamespace(
                    kinematic_state=types.SimpleNamespace(transforms_snapshot="SNAPSHOT"),
                    manipulator_state=types.SimpleNamespace(
                        gripper_open_percentage=sdk.gripper_pct, is_gripper_holding_item=sdk.holding),
                )

        m["bosdyn.client.robot_state"].RobotStateClient = RobotStateClient

        class ImageClient:
            default_service_name = "image"

            def get_image_from_sources(self, sources, **kw):
                sdk.call("get_image_from_sources", sources, **kw)
                return ["IMAGE"]

        m["bosdyn.client.image"].ImageClient = ImageClient

        clients = {"lease": LeaseClient(), "robot-command": RobotCommandClient(),
                   "robot-state": RobotStateClient(), "image": ImageClient()}

        class TimeSync:
            def wait_for_sync(self, timeout_sec=3.0):
                sdk.call("time_sync.wait_for_sync", timeout_sec=timeout_sec)

        class Robot:
            def __init__(self, host):
                self.host = host
                self.time_sync = TimeSync()

            def authenticate(self, username, password, timeout=None):
                sdk.call("authenticate", username, password, timeout=timeout)

            def is_estopped(self, timeout=None):
                sdk.call("is_estopped")
                return sdk.estopped

            def ensure_client(self, name):
                return clients[name]

            def power_on(self, timeout_sec=20):
                sdk.call("power_on", timeout_sec=timeout_sec)

            def power_off(self, cut_immediately=False, timeout_sec=20):
                sdk.call("power_off", cut_immediately=cut_immediately, timeout_sec=timeout_sec)

        class Sdk:
            def create_robot(self, host):
                sdk.call("create_robot", host)
                return Robot(host)

        def create_standard_sdk(name):
            sdk.call("create_standard_sdk", name)
            return Sdk()

        m["bosdyn.client"].create_standard_sdk = create_standard_sdk
        return m


@pytest.fixture
def sdk(monkeypatch):
    s = SDK()
    monkeypatch.setenv("BOSDYN_CLIENT_USERNAME", "user")
    monkeypatch.setenv("BOSDYN_CLIENT_PASSWORD", "secret")
    with mock.patch.dict(sys.modules, s.modules):
        yield s


def spot_hello(rid=0, live=True, **config):
    c = {"host": "192.168.80.3"}
    c.update(config)
    return hello(rid, robot="spot", live=live, config=c)


def codes(s):
    return [None if r["ok"] else r["error"]["code"] for r in s.responses]


LIFECYCLE = ["create_standard_sdk", "create_robot", "authenticate", "time_sync.wait_for_sync", "is_estopped",
             "lease.acquire", "LeaseKeepAlive", "power_on", "blocking_stand"]


def test_live_lifecycle_order(sdk):
    s = run_session([spot_hello(0), {"id": 1, "op": "shutdown"}])
    assert codes(s) == [None, None]
    assert s.responses[0] == {"id": 0, "ok": True, "protocol": "ivntr.bridge/1", "robot": "spot", "live": True}
    assert sdk.names()[: len(LIFECYCLE)] == LIFECYCLE
    assert sdk.find("create_standard_sdk")[0][1] == ("ivntr-bridge",)
    assert sdk.find("authenticate")[0][1] == ("user", "secret")
    ka = sdk.find("LeaseKeepAlive")[0][2]
    assert ka == {"must_acquire": False, "return_at_exit": True}
    assert sdk.find("power_on")[0][2] == {"timeout_sec": 20.0}
    assert sdk.find("blocking_stand")[0][2] == {"timeout_sec": 10.0}
    # shutdown: safe power off, then the lease back
    assert sdk.names()[len(LIFECYCLE):] == ["power_off", "keepalive.shutdown", "lease.return_lease"]
    assert sdk.find("power_off")[0][2] == {"cut_immediately": False, "timeout_sec": 20.0}
    assert s.names() == ["authenticate", "time_sync", "acquire_lease", "power_on", "stand", "power_off",
                         "return_lease"]


def test_estopped_refuses_before_lease_or_power(sdk):
    sdk.estopped = True
    s = run_session([spot_hello(0), cmd(1, "navigate", pose=IDENT)])
    assert codes(s) == ["estopped", "protocol"]
    n = sdk.names()
    assert "is_estopped" in n
    for forbidden in ("lease.acquire", "LeaseKeepAlive", "power_on", "blocking_stand", "robot_command", "power_off"):
        assert forbidden not in n


def test_every_command_has_an_end_time(sdk):
    t0 = time.time()
    s = run_session(
        [
            spot_hello(0),
            cmd(1, "navigate", duration_s=8.0, pose=pm.from_xy_yaw(3, 1, 0.5)),
            cmd(2, "move_hand", duration_s=4.0, pose=[0.7, 0.1, 0.2, 1, 0, 0, 0]),
            cmd(3, "stow", duration_s=3.0, pose=[0.5, 0, 0.2, 1, 0, 0, 0]),
            cmd(4, "gripper", duration_s=2.0, open=0.5),
            cmd(5, "grasp", duration_s=2.0, object="cup", object_in_hand=IDENT),
            cmd(6, "release", duration_s=2.0, object="cup", object_in_body=[0.8, 0, 0, 1, 0, 0, 0]),
            cmd(7, "stop", duration_s=1.0),
            {"id": 8, "op": "shutdown"},
        ]
    )
    assert codes(s) == [None] * 9
    sent = sdk.find("robot_command")
    kinds = [c[1][0][0] for c in sent]
    assert kinds == ["se2", "arm_pose", "stow", "claw", "claw", "claw", "stop"]
    durations = [8.0, 4.0, 3.0, 2.0, 2.0, 2.0, 1.0]
    for c, d in zip(sent, durations):
        end = c[2]["end_time_secs"]
        assert end is not None and t0 + d - 0.01 <= end <= time.time() + d
    arm = sent[1][1][0][1]
    assert arm == {"pose": [0.7, 0.1, 0.2, 1, 0, 0, 0], "frame_name": "flat_body", "seconds": pytest.approx(3.2)}
    assert sent[0][1][0][1]["frame_name"] == "vision"


def test_navigate_goal_in_the_odometry_frame(sdk):
    # the vision frame sits at map (10, 0) turned by +90 degrees
    map_from_frame = pm.from_xy_yaw(10.0, 0.0, math.pi / 2)
    target = pm.from_xy_yaw(10.0, 3.0, math.pi / 2)  # 3 m along the frame's x axis, facing it
    s = run_session([spot_hello(0, frame="odom", map_from_frame=map_from_frame), cmd(1, "navigate", pose=target)])
    assert codes(s) == [None, None]
    goal = sdk.find("robot_command")[0][1][0][1]
    assert goal["frame_name"] == "odom"
    assert goal["goal_x"] == pytest.approx(3.0) and goal["goal_y"] == pytest.approx(0.0, abs=1e-12)
    assert goal["goal_heading"] == pytest.approx(0.0, abs=1e-12)


def test_observe_and_held_object(sdk):
    map_from_frame = pm.from_xy_yaw(1.0, 0.0, 0.0)
    obj_in_hand = [0.1, 0.0, 0.0, 1, 0, 0, 0]
    s = run_session(
        [
            spot_hello(0, map_from_frame=map_from_frame),
            {"id": 1, "op": "observe"},
            cmd(2, "grasp", object="cup", object_in_hand=obj_in_hand),
            {"id": 3, "op": "observe"},
            cmd(4, "release", object="cup", object_in_body=[0.5, 0.0, -0.5, 1, 0, 0, 0]),
            {"id": 5, "op": "observe"},
        ]
    )
    o = s.responses[1]
    assert o["body"] == [2.0, 2.0, 0.5, 1, 0, 0, 0] and o["hand"] == [2.6, 2.0, 0.8, 1, 0, 0, 0]
    assert o["gripper"] == 0.0 and o["held"] is None and o["objects"] == {}
    assert s.responses[2] == {"id": 2, "ok": True, "grasped": True}
    o = s.responses[3]
    assert o["held"] == "cup" and o["objects"]["cup"] == pytest.approx([2.7, 2.0, 0.8, 1, 0, 0, 0])
    o = s.responses[5]
    assert o["held"] is None and o["gripper"] == 1.0
    assert o["objects"] == {"cup": pytest.approx([2.5, 2.0, 0.0, 1, 0, 0, 0])}
    assert ("get_a_tform_b", ("vision", "body"), {}) in sdk.calls


def test_failed_grasp_reopens(sdk):
    sdk.holding_after_close = False
    s = run_session([spot_hello(0), cmd(1, "grasp", object="cup", object_in_hand=IDENT), {"id": 2, "op": "observe"}])
    assert s.responses[1] == {"id": 1, "ok": True, "grasped": False}
    claws = [c[1][0][1]["open"] for c in sdk.find("robot_command") if c[1][0][0] == "claw"]
    assert claws == [0.0, 1.0]
    assert s.responses[2]["held"] is None and not s.session.faulted


def test_dry_run_sends_nothing(sdk):
    s = run_session(
        [
            spot_hello(0, live=False),
            cmd(1, "navigate", pose=IDENT),
            cmd(2, "gripper", open=1.0),
            cmd(3, "capture", object="cup", duration_s=2.0),
            {"id": 4, "op": "observe"},
            cmd(5, "stop"),
            {"id": 6, "op": "shutdown"},
        ]
    )
    assert codes(s) == [None, "not_live", "not_live", None, None, None, None]
    n = sdk.names()
    assert n[:4] == ["create_standard_sdk", "create_robot", "authenticate", "time_sync.wait_for_sync"]
    for forbidden in ("is_estopped", "lease.acquire", "LeaseKeepAlive", "power_on", "blocking_stand",
                      "robot_command", "power_off", "lease.return_lease", "keepalive.shutdown"):
        assert forbidden not in n
    assert sdk.find("get_image_from_sources")[0][1] == (["hand_color_image"],)
    assert s.names() == ["authenticate", "time_sync", "capture"]


def _assert_safe_exit(sdk):
    n = sdk.names()
    assert sdk.find("power_off")[-1][2] == {"cut_immediately": False, "timeout_sec": 20.0}
    assert "lease.return_lease" in n and "keepalive.shutdown" in n
    assert n.index("lease.return_lease") > n.index("power_off")


def test_eof_powers_off_and_returns_lease(sdk):
    s = run_session([spot_hello(0), cmd(1, "navigate", pose=IDENT)])
    assert s.code == 0 and s.session.ended_by == "eof"
    _assert_safe_exit(sdk)


def test_unexpected_exception_powers_off_and_returns_lease(sdk):
    sdk.raise_on["get_robot_state"] = AttributeError("a bug")  # not an SDK error
    s = run_session([spot_hello(0), {"id": 1, "op": "observe"}, {"id": 2, "op": "observe"}])
    assert s.code == 1 and codes(s) == [None, "internal"]
    _assert_safe_exit(sdk)


def test_connection_lost_faults_and_still_makes_safe(sdk):
    sdk.raise_on["robot_command"] = sdk.ex.UnableToConnectToRobotError("link down")
    s = run_session([spot_hello(0), cmd(1, "navigate", pose=IDENT), cmd(2, "navigate", pose=IDENT),
                     {"id": 3, "op": "observe"}])
    assert codes(s) == [None, "connection", "faulted", None]
    assert len(sdk.find("robot_command")) == 2  # the failed navigate and the safe stop's stop; no second navigate
    assert sdk.find("robot_command")[-1][1][0][0] == "stop"
    _assert_safe_exit(sdk)
    assert {"call": "fault", "kind": "connection"} in s.calls and no_motion_after_fault(s.calls)
    assert s.names()[-3:] == ["stop", "power_off", "return_lease"]


def test_lease_lost_mid_run(sdk):
    sdk.raise_on["robot_command"] = sdk.ex.LeaseUseError("revoked")
    s = run_session([spot_hello(0), cmd(1, "move_hand", pose=IDENT), cmd(2, "stow", pose=IDENT),
                     {"id": 3, "op": "shutdown"}])
    assert codes(s) == [None, "lease", "faulted", None]
    _assert_safe_exit(sdk)


def test_power_off_failure_still_returns_lease(sdk):
    sdk.raise_on["power_off"] = sdk.ex.TimedOutError("no answer")
    s = run_session([spot_hello(0), {"id": 1, "op": "shutdown"}])
    assert codes(s) == [None, None]
    assert "lease.return_lease" in sdk.names()
    assert [c for c in s.calls if c["call"] == "power_off"][0]["ok"] is False


def test_command_timeout_stops_and_faults(sdk):
    sdk.feedback_done = False
    t0 = time.monotonic()
    s = run_session([spot_hello(0), cmd(1, "navigate", duration_s=0.3, pose=IDENT), cmd(2, "navigate", pose=IDENT)])
    assert codes(s) == [None, "timeout", "faulted"]
    assert time.monotonic() - t0 < 3.0
    kinds = [c[1][0][0] for c in sdk.find("robot_command")]
    assert kinds == ["se2", "stop"]
    _assert_safe_exit(sdk)
    assert [c["call"] for c in s.calls][5:] == ["command", "stop", "fault", "power_off", "return_lease"]


def test_unreachable_host_answers_quickly(sdk):
    sdk.raise_on["authenticate"] = sdk.ex.UnableToConnectToRobotError("connection refused")
    t0 = time.monotonic()
    s = run_session([spot_hello(0, connect_timeout_s=1.0)])
    assert codes(s) == ["unreachable"] and time.monotonic() - t0 < 1.0
    assert "lease.acquire" not in sdk.names()


def test_hanging_host_answers_unreachable_after_connect_timeout(sdk):
    sdk.hang_on.add("authenticate")
    t0 = time.monotonic()
    s = run_session([spot_hello(0, connect_timeout_s=0.2)])
    assert codes(s) == ["unreachable"] and time.monotonic() - t0 < 2.0
    assert sdk.find("authenticate")[0][2] == {"timeout": 0.2}


def test_invalid_login_is_auth(sdk):
    sdk.raise_on["authenticate"] = sdk.modules["bosdyn.client.auth"].InvalidLoginError("wrong password")
    s = run_session([spot_hello(0)])
    assert codes(s) == ["auth"]


def test_missing_credentials_is_auth(sdk, monkeypatch):
    monkeypatch.delenv("BOSDYN_CLIENT_PASSWORD")
    s = run_session([spot_hello(0)])
    assert codes(s) == ["auth"] and "BOSDYN_CLIENT_PASSWORD" in s.responses[0]["error"]["message"]
    assert "authenticate" not in sdk.names()


def test_lease_already_claimed(sdk):
    sdk.raise_on["lease.acquire"] = sdk.lease_mod.ResourceAlreadyClaimedError("the tablet has it")
    s = run_session([spot_hello(0), {"id": 1, "op": "observe"}])
    assert codes(s) == ["lease", "protocol"]
    for forbidden in ("LeaseKeepAlive", "power_on", "power_off", "lease.return_lease"):
        assert forbidden not in sdk.names()


def test_power_on_failure_returns_the_lease(sdk):
    sdk.raise_on["power_on"] = sdk.modules["bosdyn.client.robot_command"].NotPoweredOnError("motor fault")
    s = run_session([spot_hello(0)])
    assert codes(s) == ["power"]
    _assert_safe_exit(sdk)


def test_sdk_missing(monkeypatch):
    monkeypatch.setenv("BOSDYN_CLIENT_USERNAME", "user")
    monkeypatch.setenv("BOSDYN_CLIENT_PASSWORD", "secret")
    with mock.patch.dict(sys.modules, {"bosdyn": None}):
        s = run_session([spot_hello(0), spot_hello(1, live=False)])
    assert codes(s) == ["sdk_missing", "sdk_missing"]
    assert "pip install bosdyn-client" in s.responses[0]["error"]["message"]


def test_spot_config_validated(sdk):
    s = run_session([hello(0, robot="spot", config={}), spot_hello(1, frame="world"),
                     spot_hello(2, port=443), spot_hello(3, connect_timeout_s=0)])
    assert codes(s) == ["bad_request"] * 4
    assert sdk.calls == []
