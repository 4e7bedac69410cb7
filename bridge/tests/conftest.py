"""Shared helpers: run the bridge in-process (a Session over byte streams) or as the real
subprocess the Rust side starts (``python3 -m ivntr_bridge`` with PYTHONPATH=bridge)."""

from __future__ import annotations

import io
import json
import os
import queue
import signal
import subprocess
import sys
import threading
from pathlib import Path
from typing import Any, Iterable

import pytest

BRIDGE_DIR = Path(__file__).resolve().parents[1]
if str(BRIDGE_DIR) not in sys.path:
    sys.path.insert(0, str(BRIDGE_DIR))

from ivntr_bridge.record import Recorder  # noqa: E402
from ivntr_bridge.session import Session  # noqa: E402

PROTOCOL = "ivntr.bridge/1"


def hello(rid: int = 0, robot: str = "fake", live: bool = True, config: dict | None = None, **extra: Any) -> dict:
    req = {"id": rid, "op": "hello", "protocol": PROTOCOL, "robot": robot, "live": live}
    if config is not None:
        req["config"] = config
    req.update(extra)
    return req


def cmd(rid: int, skill: str, duration_s: float = 5.0, **fields: Any) -> dict:
    return {"id": rid, "op": "command", "skill": skill, "duration_s": duration_s, **fields}


def _line(r: Any) -> bytes:
    if isinstance(r, bytes):
        return r if r.endswith(b"\n") else r + b"\n"
    if isinstance(r, str):
        return (r + "\n").encode()
    return (json.dumps(r) + "\n").encode()


class InProcess:
    """The outcome of one in-process session."""

    def __init__(self, requests: Iterable[Any], backends: dict | None = None) -> None:
        data = b"".join(_line(r) for r in requests)
        self.out = io.BytesIO()
        self.recorder = Recorder(None)
        self.session = Session(io.BytesIO(data), self.out, self.recorder, backends=backends)
        self.code = self.session.run()
        self.raw = self.out.getvalue()
        self.responses = [json.loads(l) for l in self.raw.decode().splitlines()]

    @property
    def calls(self) -> list[dict]:
        return self.recorder.calls

    def names(self) -> list[str]:
        return [c["call"] for c in self.calls]


def run_session(requests: Iterable[Any], backends: dict | None = None) -> InProcess:
    return InProcess(requests, backends)


class Bridge:
    """The bridge as a subprocess, with a reader thread so reads can time out."""

    def __init__(self, tmp_path: Path, env: dict | None = None) -> None:
        self.record_path = tmp_path / "record.jsonl"
        full_env = dict(os.environ)
        full_env.update({"PYTHONPATH": str(BRIDGE_DIR), "IVNTR_BRIDGE_RECORD": str(self.record_path),
                         "PYTHONFAULTHANDLER": "1"})
        full_env.update(env or {})
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "ivntr_bridge"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            env=full_env,
        )
        self.lines: "queue.Queue[bytes | None]" = queue.Queue()
        self.stdout_raw = b""
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.stdout_raw += line
            self.lines.put(line)
        self.lines.put(None)

    def send(self, req: Any) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.write(_line(req))
        self.proc.stdin.flush()

    def response(self, timeout: float = 5.0) -> dict | None:
        """The next response, or None at EOF; raises queue.Empty on timeout."""
        line = self.lines.get(timeout=timeout)
        return None if line is None else json.loads(line)

    def request(self, req: Any, timeout: float = 5.0) -> dict:
        self.send(req)
        r = self.response(timeout)
        assert r is not None, "bridge closed stdout"
        return r

    def close_stdin(self) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.close()

    def signal(self, sig: int) -> None:
        self.proc.send_signal(sig)

    def wait(self, timeout: float = 10.0) -> int:
        """The exit status; on a timeout, abort the bridge and fail with its stack dump."""
        try:
            return self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.send_signal(signal.SIGABRT)  # PYTHONFAULTHANDLER: dumps every thread's stack
            self.proc.wait()
            pytest.fail(f"bridge did not exit within {timeout} s; stderr:\n{self.stderr()}")

    def stderr(self) -> str:
        assert self.proc.stderr is not None
        return self.proc.stderr.read().decode(errors="replace")

    def records(self) -> list[dict]:
        if not self.record_path.exists():
            return []
        return [json.loads(l) for l in self.record_path.read_text().splitlines() if l.strip()]

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()


@pytest.fixture
def bridge(tmp_path: Path):
    """Start bridges on demand; kill any still running at the end."""
    started: list[Bridge] = []

    def start(env: dict | None = None) -> Bridge:
        d = tmp_path / f"bridge{len(started)}"
        d.mkdir()
        b = Bridge(d, env)
        started.append(b)
        return b

    yield start
    for b in started:
        if b.proc.poll() is None:
            b.kill()
            print(f"bridge {b.proc.pid} was still running; its stderr:\n{b.stderr()}")
        for s in (b.proc.stdin, b.proc.stdout, b.proc.stderr):
            try:
                if s is not None:
                    s.close()
            except OSError:
                pass


def no_motion_after_fault(records: list[dict]) -> bool:
    """True when no motion command (or capture) was recorded after the first fault record
    that ends motion (grasp_fail is not such a fault)."""
    seen = False
    for r in records:
        if r["call"] == "fault" and r.get("kind") != "grasp_fail":
            seen = True
        elif seen and r["call"] in ("command", "capture"):
            return False
    return True


SIGNALS = {"SIGINT": signal.SIGINT, "SIGTERM": signal.SIGTERM}
