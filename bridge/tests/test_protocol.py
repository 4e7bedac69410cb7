"""The framing and rules of ivntr.bridge/1, independent of the robot."""

from __future__ import annotations

import json

from conftest import PROTOCOL, cmd, hello, run_session

IDENT = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]


def codes(responses):
    return [None if r["ok"] else r["error"]["code"] for r in responses]


def test_hello_answers_protocol_robot_live():
    s = run_session([hello(7, live=False)])
    assert s.responses == [{"id": 7, "ok": True, "protocol": PROTOCOL, "robot": "fake", "live": False}]
    assert s.code == 0 and s.session.ended_by == "eof"


def test_hello_must_come_first():
    s = run_session([{"id": 1, "op": "observe"}, cmd(2, "navigate", pose=IDENT), hello(3), {"id": 4, "op": "observe"}])
    assert codes(s.responses) == ["protocol", "protocol", None, None]
    assert [r["id"] for r in s.responses] == [1, 2, 3, 4]


def test_version_mismatch_then_retry():
    bad = hello(1)
    bad["protocol"] = "ivntr.bridge/2"
    s = run_session([bad, hello(2)])
    assert codes(s.responses) == ["protocol", None]
    assert "ivntr.bridge/1" in s.responses[0]["error"]["message"]


def test_second_hello_refused():
    s = run_session([hello(1), hello(2)])
    assert codes(s.responses) == [None, "protocol"]


def test_hello_fields_validated():
    no_live = hello(1)
    del no_live["live"]
    s = run_session([no_live, hello(2, robot="atlas"), hello(3, extra_field=1), hello(4, live="yes"),
                     hello(5, config=[1])])
    assert codes(s.responses) == ["bad_request"] * 5


def test_malformed_lines_answer_null_id():
    s = run_session(
        [
            "this is not json",
            "[1, 2, 3]",
            '{"op": "observe"}',
            '{"id": -1, "op": "observe"}',
            '{"id": true, "op": "observe"}',
            '{"id": 1.5, "op": "observe"}',
            '{"id": 18446744073709551616, "op": "observe"}',
            b'{"id": 1, "op": "\xff"}',
            '{"id": 1, "op": "hello", "x": NaN}',
        ]
    )
    assert len(s.responses) == 9
    for r in s.responses:
        assert r["id"] is None and r["ok"] is False and r["error"]["code"] == "bad_request"
        assert r["error"]["message"]


def test_missing_op_keeps_the_id():
    s = run_session(['{"id": 5}', '{"id": 6, "op": 3}'])
    assert [(r["id"], r["error"]["code"]) for r in s.responses] == [(5, "bad_request"), (6, "bad_request")]


def test_unknown_op_skill_field():
    s = run_session(
        [
            hello(0),
            {"id": 1, "op": "dance"},
            cmd(2, "moonwalk"),
            cmd(3, "navigate", pose=IDENT, speed=2),
            {"id": 4, "op": "observe", "verbose": True},
            {"id": 5, "op": "command", "skill": "navigate", "pose": IDENT},  # no duration_s
            cmd(6, "navigate", pose=[0, 0, 0, 1, 0, 0]),  # 6 numbers
            cmd(7, "navigate", pose=[0, 0, 0, 2, 0, 0, 0]),  # not unit
            cmd(8, "gripper", open=1.5),
            cmd(9, "navigate", duration_s=0, pose=IDENT),
            cmd(10, "grasp", object="", object_in_hand=IDENT),
            {"id": 11, "op": "shutdown", "now": True},
            {"id": 12, "op": "observe"},
        ]
    )
    assert codes(s.responses) == [None] + ["bad_request"] * 11 + [None]
    assert [r["id"] for r in s.responses] == list(range(13))


def test_one_response_per_request_in_order():
    reqs = [hello(100)] + [{"id": 100 + i, "op": "observe"} for i in range(1, 20)] + ["garbage", "", "   "]
    s = run_session(reqs)
    # blank lines are no requests; garbage is answered with id null
    assert [r["id"] for r in s.responses] == list(range(100, 120)) + [None]


def test_shutdown_answers_and_ends():
    s = run_session([hello(1), {"id": 2, "op": "shutdown"}, {"id": 3, "op": "observe"}])
    assert s.responses[-1] == {"id": 2, "ok": True}
    assert len(s.responses) == 2 and s.code == 0 and s.session.ended_by == "shutdown"


def test_shutdown_before_hello_is_allowed():
    s = run_session([{"id": 1, "op": "shutdown"}])
    assert s.responses == [{"id": 1, "ok": True}] and s.code == 0


def test_stop_without_duration_is_allowed():
    s = run_session([hello(1), {"id": 2, "op": "command", "skill": "stop"}])
    assert s.responses[1] == {"id": 2, "ok": True}


def test_responses_are_compact_single_lines():
    s = run_session([hello(1), {"id": 2, "op": "observe"}])
    for line in s.raw.decode().splitlines():
        assert json.loads(line) and "\n" not in line and ": " not in line


def test_subprocess_stdout_is_only_responses(bridge):
    b = bridge()
    assert b.request(hello(1))["ok"]
    assert b.request("nonsense")["id"] is None
    assert b.request({"id": 3, "op": "shutdown"}) == {"id": 3, "ok": True}
    assert b.wait() == 0
    lines = b.stdout_raw.decode().splitlines()
    assert len(lines) == 3 and all(isinstance(json.loads(l), dict) for l in lines)
