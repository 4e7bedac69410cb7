"""The fake robot: drift, rigid hand/object motion, grasping, determinism, dry run."""

from __future__ import annotations

import math

from conftest import cmd, hello, run_session

from ivntr_bridge import pose as pm

IDENT = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]
CUP_IN_HAND = [0.05, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]


def world(**extra):
    w = {
        "body": [0.0, 0.0, 0.5, 1.0, 0.0, 0.0, 0.0],
        "hand": [0.6, 0.0, 0.8, 1.0, 0.0, 0.0, 0.0],
        "gripper": 0.0,
        "objects": {"cup": [0.65, 0.0, 0.8, 1.0, 0.0, 0.0, 0.0], "box": [3.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0]},
    }
    w.update(extra)
    return w


def config(**extra):
    c = {"seed": 3, "drift_m": 0.0, "drift_deg": 0.0, "faults": [], "world": world()}
    c.update(extra)
    return c


def observe(rid):
    return {"id": rid, "op": "observe"}


def last_observation(s):
    return [r for r in s.responses if "body" in r][-1]


def test_navigate_without_drift_lands_exactly():
    target = pm.from_xy_yaw(2.0, -1.0, 0.7, z=0.5)
    s = run_session([hello(0, config=config()), cmd(1, "navigate", pose=target), observe(2)])
    obs = s.responses[2]
    assert obs["body"] == target
    # the hand kept its body-relative pose
    assert pm.compose(pm.inverse(obs["body"]), obs["hand"]) == pytest_approx([0.6, 0.0, 0.3, 1, 0, 0, 0])


def pytest_approx(v, tol=1e-9):
    class Approx:
        def __eq__(self, other):
            return len(other) == len(v) and all(abs(a - b) <= tol for a, b in zip(other, v))

        def __repr__(self):
            return repr(v)

    return Approx()


def test_drift_distance_and_turn():
    drift_m, drift_deg = 0.05, 3.0
    targets = [pm.from_xy_yaw(0.3 * i, 0.1 * i, 0.2 * i, z=0.5) for i in range(30)]
    reqs = [hello(0, config=config(drift_m=drift_m, drift_deg=drift_deg))]
    for i, t in enumerate(targets):
        reqs += [cmd(2 * i + 1, "navigate", pose=t), observe(2 * i + 2)]
    s = run_session(reqs)
    obs = [r for r in s.responses if "body" in r]
    turns = []
    for t, o in zip(targets, obs):
        assert math.isclose(pm.planar_distance(o["body"], t), drift_m, abs_tol=1e-9)
        assert o["body"][2] == t[2]
        turn = math.degrees(pm.angle_diff(pm.yaw(o["body"]), pm.yaw(t)))
        assert abs(turn) <= drift_deg + 1e-9
        turns.append(turn)
    assert max(turns) - min(turns) > 1.0  # really random, not a constant offset


def test_determinism_per_seed():
    def run(seed):
        reqs = [hello(0, config=config(seed=seed, drift_m=0.1, drift_deg=5.0))]
        for i in range(10):
            reqs += [cmd(2 * i + 1, "navigate", pose=pm.from_xy_yaw(i, 0, 0)), observe(2 * i + 2)]
        return run_session(reqs).raw

    assert run(11) == run(11)
    assert run(11) != run(12)


def test_grasp_carry_release():
    s = run_session(
        [
            hello(0, config=config()),
            cmd(1, "grasp", object="cup", object_in_hand=CUP_IN_HAND),
            observe(2),
            cmd(3, "navigate", pose=pm.from_xy_yaw(1.0, 2.0, math.pi / 2, z=0.5)),
            observe(4),
            cmd(5, "move_hand", pose=[0.5, 0.2, 0.1, 1, 0, 0, 0]),
            observe(6),
            cmd(7, "release", object="cup", object_in_body=[0.7, 0.0, -0.5, 1, 0, 0, 0]),
            observe(8),
        ]
    )
    assert s.responses[1] == {"id": 1, "ok": True, "grasped": True}
    o = s.responses[2]
    assert o["held"] == "cup" and o["gripper"] == 0.0
    assert o["objects"]["cup"] == pytest_approx(pm.compose(o["hand"], CUP_IN_HAND))
    for o in (s.responses[4], s.responses[6]):
        assert o["held"] == "cup"
        assert o["objects"]["cup"] == pytest_approx(pm.compose(o["hand"], CUP_IN_HAND))
    assert s.responses[6]["hand"] == pytest_approx(pm.compose(s.responses[6]["body"], [0.5, 0.2, 0.1, 1, 0, 0, 0]))
    o = s.responses[8]
    assert o["held"] is None and o["gripper"] == 1.0
    assert o["objects"]["cup"] == pytest_approx(pm.compose(o["body"], [0.7, 0.0, -0.5, 1, 0, 0, 0]))
    assert o["objects"]["cup"][:2] == pytest_approx([1.0, 2.7])
    assert o["objects"]["box"] == [3.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0]  # untouched


def test_stow_gripper_and_capture():
    s = run_session(
        [
            hello(0, config=config()),
            cmd(1, "stow", pose=[0.4, 0.0, 0.2, 1, 0, 0, 0]),
            cmd(2, "gripper", open=0.5),
            cmd(3, "capture", object="box"),
            observe(4),
        ]
    )
    assert all(r["ok"] for r in s.responses)
    o = s.responses[4]
    assert o["hand"] == pytest_approx([0.4, 0.0, 0.7, 1, 0, 0, 0]) and o["gripper"] == 0.5
    assert {"call": "capture", "object": "box"} in s.calls


def test_grasp_release_refusals():
    s = run_session(
        [
            hello(0, config=config()),
            cmd(1, "grasp", object="ghost", object_in_hand=IDENT),
            cmd(2, "release", object="cup", object_in_body=IDENT),
            cmd(3, "grasp", object="cup", object_in_hand=IDENT),
            cmd(4, "grasp", object="box", object_in_hand=IDENT),
        ]
    )
    assert [r["ok"] for r in s.responses] == [True, False, False, True, False]
    assert s.responses[1]["error"]["code"] == "bad_request"


def test_grasp_fail_once_at_or_after_index():
    s = run_session(
        [
            hello(0, config=config(faults=[{"kind": "grasp_fail", "at": 1}])),
            cmd(1, "grasp", object="cup", object_in_hand=CUP_IN_HAND),  # index 0: before the fault
            cmd(2, "release", object="cup", object_in_body=[0.65, 0, 0.3, 1, 0, 0, 0]),  # index 1
            cmd(3, "grasp", object="cup", object_in_hand=CUP_IN_HAND),  # index 2: fails
            observe(4),
            cmd(5, "grasp", object="cup", object_in_hand=CUP_IN_HAND),  # index 3: succeeds
        ]
    )
    assert s.responses[1]["grasped"] is True
    assert s.responses[3] == {"id": 3, "ok": True, "grasped": False}
    o = s.responses[4]
    assert o["held"] is None and o["gripper"] == 1.0
    assert o["objects"]["cup"] == pytest_approx([0.65, 0, 0.8, 1, 0, 0, 0])  # stayed where released
    assert s.responses[5]["grasped"] is True
    assert not s.session.faulted


def test_opening_the_gripper_drops_the_held_object():
    s = run_session(
        [
            hello(0, config=config()),
            cmd(1, "grasp", object="cup", object_in_hand=CUP_IN_HAND),
            cmd(2, "gripper", open=1.0),
            cmd(3, "navigate", pose=pm.from_xy_yaw(5, 5, 0, z=0.5)),
            observe(4),
        ]
    )
    o = s.responses[4]
    assert o["held"] is None and o["objects"]["cup"][:2] == pytest_approx([0.65, 0.0])


def test_live_lifecycle_and_shutdown_records():
    s = run_session([hello(0, config=config()), cmd(1, "navigate", pose=IDENT), {"id": 2, "op": "shutdown"}])
    assert s.names() == [
        "authenticate", "time_sync", "acquire_lease", "power_on", "stand",
        "command", "power_off", "return_lease",
    ]
    assert s.calls[5]["skill"] == "navigate" and s.calls[5]["pose"] == IDENT
    assert s.calls[-1] == {"call": "return_lease", "ok": True}


def test_dry_run_refuses_motion_without_lease_or_power():
    s = run_session(
        [
            hello(0, live=False, config=config()),
            cmd(1, "navigate", pose=IDENT),
            cmd(2, "move_hand", pose=IDENT),
            cmd(3, "gripper", open=1.0),
            cmd(4, "grasp", object="cup", object_in_hand=IDENT),
            cmd(5, "capture", object="cup"),
            cmd(6, "stop"),
            observe(7),
            {"id": 8, "op": "shutdown"},
        ]
    )
    codes = [None if r["ok"] else r["error"]["code"] for r in s.responses]
    assert codes == [None, "not_live", "not_live", "not_live", "not_live", None, None, None, None]
    assert s.names() == ["authenticate", "time_sync", "capture"]


def test_faulted_session_refuses_all_but_stop_observe_shutdown():
    s = run_session(
        [
            hello(0, config=config(faults=[{"kind": "drop", "at": 1}])),
            cmd(1, "navigate", pose=IDENT),  # index 0
            cmd(2, "navigate", pose=IDENT),  # index 1: the link drops
            cmd(3, "navigate", pose=IDENT),
            cmd(4, "capture", object="cup"),
            cmd(5, "stop"),
            observe(6),
            {"id": 7, "op": "shutdown"},
        ]
    )
    codes = [None if r["ok"] else r["error"]["code"] for r in s.responses]
    assert codes == [None, None, "connection", "faulted", "faulted", None, None, None]
    names = s.names()
    assert names[names.index("fault"):] == ["fault", "stop", "power_off", "return_lease"]


def test_unexpected_exception_answers_internal_and_safe_stops():
    from ivntr_bridge.fake import FakeRobot

    class Broken(FakeRobot):
        def observe(self):
            raise RuntimeError("boom")

    s = run_session(
        [hello(0, config=config()), observe(1), observe(2)],
        backends={"fake": lambda c, r: Broken(c, r)},
    )
    assert s.code == 1 and s.session.ended_by == "exception"
    assert s.responses[-1]["id"] == 1 and s.responses[-1]["error"]["code"] == "internal"
    assert len(s.responses) == 2
    assert s.names()[-2:] == ["power_off", "return_lease"]


def test_failed_hello_undoes_partial_lifecycle():
    from ivntr_bridge.fake import FakeRobot
    from ivntr_bridge.protocol import BridgeError

    class NoPower(FakeRobot):
        def connect(self, live):
            super().connect(live)
            raise BridgeError("power", "motors refused")

    s = run_session([hello(0, config=config()), observe(1)], backends={"fake": lambda c, r: NoPower(c, r)})
    assert [r["error"]["code"] for r in s.responses] == ["power", "protocol"]
    assert s.names()[-2:] == ["power_off", "return_lease"]
    assert s.names().count("return_lease") == 1
