"""Faults and exit paths of the real subprocess: the robot is made safe however it ends."""

from __future__ import annotations

import queue
import signal
import time

import pytest

from conftest import cmd, hello, no_motion_after_fault

IDENT = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]
WORLD = {"objects": {"cup": [0.6, 0.0, 0.3, 1.0, 0.0, 0.0, 0.0]}}


def fake_config(*faults):
    return {"seed": 1, "drift_m": 0.02, "drift_deg": 1.0, "faults": [{"kind": k, "at": a} for k, a in faults],
            "world": WORLD}


def names(records):
    return [r["call"] for r in records]


def assert_safe(records, powered_off_by_fault=False):
    n = names(records)
    assert "power_off" in n and "return_lease" in n
    assert n.index("return_lease") > n.index("power_off")
    assert n.count("return_lease") == 1
    assert no_motion_after_fault(records)


@pytest.mark.parametrize("kind,code", [("drop", "connection"), ("lease_lost", "lease"), ("estop", "estopped")])
def test_fault_then_no_motion_then_safe_exit(bridge, kind, code):
    b = bridge()
    assert b.request(hello(0, config=fake_config((kind, 1))))["ok"]
    assert b.request(cmd(1, "navigate", pose=IDENT))["ok"]  # index 0
    r = b.request(cmd(2, "navigate", pose=IDENT))  # index 1: the fault
    assert r["error"]["code"] == code
    assert b.request(cmd(3, "move_hand", pose=IDENT))["error"]["code"] == "faulted"
    assert b.request(cmd(4, "grasp", object="cup", object_in_hand=IDENT))["error"]["code"] == "faulted"
    assert b.request(cmd(5, "stop"))["ok"]
    assert b.request({"id": 6, "op": "observe"})["ok"]
    b.close_stdin()
    assert b.wait() == 0
    recs = b.records()
    assert [r for r in recs if r["call"] == "fault"] == [{"call": "fault", "kind": kind, "at": 1}]
    assert names(recs).count("command") == 1
    assert_safe(recs)
    if kind == "lease_lost":
        assert recs[-1] == {"call": "return_lease", "ok": False, "error": "lease lost"}
    if kind == "estop":
        cut = [r for r in recs if r["call"] == "power_off"]
        assert cut == [{"call": "power_off", "ok": True, "cause": "estop"}]  # not powered off twice


def test_timeout_fault_hangs_until_sigterm(bridge):
    b = bridge()
    assert b.request(hello(0, config=fake_config(("timeout", 0))))["ok"]
    b.send(cmd(1, "navigate", pose=IDENT))
    with pytest.raises(queue.Empty):
        b.response(timeout=0.4)
    b.signal(signal.SIGTERM)
    assert b.wait() == 143
    recs = b.records()
    assert names(recs)[-4:] == ["fault", "stop", "power_off", "return_lease"]
    assert_safe(recs)
    assert b.response(timeout=1) is None  # no answer was ever written


def test_timeout_then_sigkill_leaves_the_lease(bridge):
    b = bridge()
    assert b.request(hello(0, config=fake_config(("timeout", 0))))["ok"]
    b.send(cmd(1, "navigate", pose=IDENT))
    time.sleep(0.2)
    b.signal(signal.SIGKILL)
    assert b.wait() == -signal.SIGKILL
    recs = b.records()
    assert names(recs)[-1] == "fault" and "return_lease" not in names(recs)


def test_crash_exits_70_without_safe_stop(bridge):
    b = bridge()
    assert b.request(hello(0, config=fake_config(("crash", 1))))["ok"]
    assert b.request(cmd(1, "navigate", pose=IDENT))["ok"]
    b.send(cmd(2, "navigate", pose=IDENT))
    assert b.response(timeout=5) is None
    assert b.wait() == 70
    recs = b.records()
    assert names(recs)[-1] == "fault" and recs[-1]["kind"] == "crash"
    assert "power_off" not in names(recs) and "return_lease" not in names(recs)
    assert no_motion_after_fault(recs)


def test_eof_stops_safely_and_exits_0(bridge):
    b = bridge()
    assert b.request(hello(0, config=fake_config()))["ok"]
    assert b.request(cmd(1, "navigate", pose=IDENT))["ok"]
    b.close_stdin()
    assert b.wait() == 0
    assert b.response(timeout=1) is None  # EOF: no response
    recs = b.records()
    assert names(recs) == ["authenticate", "time_sync", "acquire_lease", "power_on", "stand", "command",
                           "power_off", "return_lease"]


@pytest.mark.parametrize("sig,status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_stops_safely(bridge, sig, status):
    b = bridge()
    assert b.request(hello(0, config=fake_config()))["ok"]
    assert b.request(cmd(1, "navigate", pose=IDENT))["ok"]
    b.signal(sig)
    assert b.wait() == status
    assert names(b.records())[-2:] == ["power_off", "return_lease"]


def test_shutdown_exits_0_with_safe_stop(bridge):
    b = bridge()
    assert b.request(hello(0, config=fake_config()))["ok"]
    assert b.request({"id": 1, "op": "shutdown"}) == {"id": 1, "ok": True}
    assert b.wait() == 0
    assert names(b.records())[-2:] == ["power_off", "return_lease"]


def test_dry_run_subprocess_records_no_lease_or_power(bridge):
    b = bridge()
    assert b.request(hello(0, live=False, config=fake_config()))["ok"]
    assert b.request(cmd(1, "navigate", pose=IDENT))["error"]["code"] == "not_live"
    b.signal(signal.SIGINT)
    assert b.wait() == 130
    assert names(b.records()) == ["authenticate", "time_sync"]


def test_record_is_flushed_line_by_line(bridge):
    b = bridge()
    assert b.request(hello(0, config=fake_config()))["ok"]
    assert names(b.records()) == ["authenticate", "time_sync", "acquire_lease", "power_on", "stand"]
    b.close_stdin()
    assert b.wait() == 0
