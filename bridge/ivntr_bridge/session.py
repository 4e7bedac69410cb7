"""The request loop: protocol rules, the faulted state, and the safe stop on every exit path.

The Rust side decides everything; this loop only enforces what must hold regardless of what
the Rust side sends or how it dies:

* ``hello`` first and only once; one response line per request, in order, flushed;
* after a fault (``estopped``, ``lease``, ``connection``, ``timeout``) no motion is sent
  again: every command but ``stop`` is answered ``faulted``;
* in a dry run (``live: false``) no motion command reaches the robot (``not_live``);
* whatever ends the process (``shutdown``, EOF on stdin, SIGINT/SIGTERM/SIGHUP, a broken
  stdout, an unexpected exception) the backend's safe stop runs exactly once: stop if
  moving, power off, return the lease. Signals are ignored while it runs, so a second
  Ctrl-C cannot skip returning the lease.

Exit statuses: 0 after ``shutdown``, EOF or a broken stdout; 128 + signal number after a
signal (130 SIGINT, 143 SIGTERM, 129 SIGHUP); 1 after an unexpected exception (answered
``internal`` when a request was pending).
"""

from __future__ import annotations

import signal
import sys
import traceback
from typing import Any, BinaryIO, Callable, Mapping

from . import protocol as P
from .backend import Backend
from .protocol import BridgeError
from .record import Recorder

BackendFactory = Callable[[Mapping[str, Any], Recorder], Backend]

_SIGNALS = tuple(
    s for s in (getattr(signal, n, None) for n in ("SIGINT", "SIGTERM", "SIGHUP")) if s is not None
)


def log(message: str) -> None:
    """Human logging: stderr only (stdout carries nothing but responses)."""
    try:
        print(f"ivntr-bridge: {message}", file=sys.stderr, flush=True)
    except (OSError, ValueError):
        pass


class Signalled(BaseException):
    """Raised by the signal handler to unwind to the session's ``finally``.

    A ``BaseException`` so that no backend's ``except Exception`` swallows it.
    """

    def __init__(self, signum: int) -> None:
        super().__init__(f"signal {signum}")
        self.signum = signum


def _on_signal(signum: int, _frame: Any) -> None:
    raise Signalled(signum)


def _fake_factory(config: Mapping[str, Any], recorder: Recorder) -> Backend:
    from .fake import FakeRobot

    return FakeRobot(config, recorder)


def _spot_factory(config: Mapping[str, Any], recorder: Recorder) -> Backend:
    from .spot import SpotRobot  # bosdyn itself is imported only in SpotRobot.connect

    return SpotRobot(config, recorder)


DEFAULT_BACKENDS: dict[str, BackendFactory] = {"fake": _fake_factory, "spot": _spot_factory}


class Session:
    """One bridge process's conversation with the Rust side."""

    def __init__(
        self,
        stdin: BinaryIO,
        stdout: BinaryIO,
        recorder: Recorder | None = None,
        *,
        backends: Mapping[str, BackendFactory] | None = None,
        install_signals: bool = False,
    ) -> None:
        self._in = stdin
        self._out = stdout
        self.recorder = recorder if recorder is not None else Recorder(None)
        self._factories = dict(backends or DEFAULT_BACKENDS)
        self._install_signals = install_signals and bool(_SIGNALS)
        self.backend: Backend | None = None
        self._created: list[Backend] = []
        self.live = False
        self.faulted = False
        self._command_count = 0
        self._stopped = False
        #: Why the loop ended: "shutdown", "eof", "signal", "broken_pipe" or "exception".
        self.ended_by: str | None = None

    # ------------------------------------------------------------------ the loop

    def run(self) -> int:
        """Serve requests until an exit path; always safe-stop; return the exit status."""
        code = 0
        pending: int | None = None
        try:
            if self._install_signals:
                for s in _SIGNALS:
                    signal.signal(s, _on_signal)
            while True:
                pending = None
                line = self._in.readline()
                if not line:
                    log("stdin closed: stopping the robot and exiting")
                    self.ended_by = "eof"
                    break
                if not line.strip():
                    continue  # blank lines are not requests
                try:
                    rid, req = P.parse_line(line)
                except P.RequestError as e:
                    self._send(P.err(e.rid, e.error.code, e.error.message))
                    continue
                pending = rid
                done = False
                try:
                    response, done = self._handle(rid, req)
                except BridgeError as e:
                    if e.code in P.FAULT_CODES and self.backend is not None and not self.faulted:
                        self.faulted = True
                        log(f"fault ({e.code}): {e.message}; no further motion")
                    response = P.err(rid, e.code, e.message)
                self._send(response)
                pending = None
                if done:
                    self.ended_by = "shutdown"
                    break
        except Signalled as s:
            log(f"signal {s.signum}: stopping the robot and exiting")
            self.ended_by = "signal"
            code = 128 + s.signum
        except BrokenPipeError:
            log("stdout closed: stopping the robot and exiting")
            self.ended_by = "broken_pipe"
            code = 0
        except Exception as e:  # an unexpected bug: answer, make safe, exit 1
            log("unexpected exception:\n" + traceback.format_exc())
            self.ended_by = "exception"
            code = 1
            if pending is not None:
                try:
                    self._send(P.err(pending, "internal", f"{type(e).__name__}: {e}"))
                except BaseException:
                    pass
        finally:
            self._safe_stop()
        return code

    def _send(self, response: Mapping[str, Any]) -> None:
        """Write one response line, with signals held off so a line is never cut."""
        data = P.encode(response)
        if self._install_signals:
            signal.pthread_sigmask(signal.SIG_BLOCK, _SIGNALS)
            try:
                self._out.write(data)
                self._out.flush()
            finally:
                signal.pthread_sigmask(signal.SIG_UNBLOCK, _SIGNALS)
        else:
            self._out.write(data)
            self._out.flush()

    def _safe_stop(self) -> None:
        """Safe-stop every backend created (once); signals ignored meanwhile."""
        if self._install_signals:  # first, so a signal cannot cut the stop short
            for s in _SIGNALS:
                try:
                    signal.signal(s, signal.SIG_IGN)
                except (OSError, ValueError):
                    pass
        if self._stopped:
            return
        self._stopped = True
        for b in self._created:
            try:
                b.safe_stop()
            except Exception:
                log("safe stop raised (continuing):\n" + traceback.format_exc())

    # ------------------------------------------------------------------ requests

    def _handle(self, rid: int, req: dict[str, Any]) -> tuple[dict[str, Any], bool]:
        """Answer one request; ``True`` as second value ends the session."""
        op = req["op"]
        if op not in P.OPS:
            raise P.bad(f"unknown op {op!r} (known: {', '.join(P.OPS)})")
        if op == "shutdown":
            P.check_fields(req, ("id", "op"), "shutdown")
            self._safe_stop()
            return P.ok(rid), True
        if op == "hello":
            if self.backend is not None:
                raise BridgeError("protocol", "second hello: the session is already open")
            return self._hello(rid, req), False
        if self.backend is None:
            raise BridgeError("protocol", f"`{op}` before hello: hello must be the first request")
        if op == "observe":
            P.check_fields(req, ("id", "op"), "observe")
            return P.ok(rid, **self.backend.observe()), False
        return self._command(rid, req), False

    def _hello(self, rid: int, req: dict[str, Any]) -> dict[str, Any]:
        P.check_fields(req, ("id", "op", "protocol", "robot", "live", "config"), "hello")
        version = P.require(req, "protocol", "hello")
        if version != P.PROTOCOL:
            raise BridgeError(
                "protocol", f"protocol {version!r} is not spoken here; this bridge speaks {P.PROTOCOL!r}"
            )
        robot = P.require(req, "robot", "hello")
        if robot not in self._factories:
            raise P.bad(f"hello: unknown robot {robot!r} (known: {', '.join(self._factories)})")
        live = P.as_bool(P.require(req, "live", "hello"), "live")
        config = req.get("config", {})
        if not isinstance(config, dict):
            raise P.bad("hello: `config` must be an object")
        backend = self._factories[robot](config, self.recorder)
        self._created.append(backend)
        try:
            backend.connect(live)
        except BridgeError:
            # Undo whatever was acquired; the session stays before hello (hello may be retried).
            try:
                backend.safe_stop()
            except Exception:
                log("safe stop after a failed hello raised:\n" + traceback.format_exc())
            raise
        self.backend = backend
        self.live = live
        log(f"session open: robot {robot}, {'live' if live else 'dry run'}")
        return P.ok(rid, protocol=P.PROTOCOL, robot=robot, live=live)

    def _command(self, rid: int, req: dict[str, Any]) -> dict[str, Any]:
        assert self.backend is not None
        index: int | None = None
        if req.get("skill") != "stop":
            index = self._command_count  # every command request counts, stop excluded
            self._command_count += 1
        skill, duration, args = P.command_fields(req)
        if skill == "stop":
            if self.live:
                self.backend.stop(duration)
            return P.ok(rid)
        if self.faulted:
            raise BridgeError("faulted", f"the session is faulted: `{skill}` refused, only stop, observe and shutdown")
        if skill in P.MOTION_SKILLS and not self.live:
            raise BridgeError("not_live", f"`{skill}` refused: the session is a dry run (live: false)")
        assert index is not None
        return P.ok(rid, **self.backend.command(index, skill, duration, args))


def main() -> int:
    """Entry point of ``python3 -m ivntr_bridge``: serve stdin/stdout, return the status."""
    import os

    session = Session(
        sys.stdin.buffer, sys.stdout.buffer, Recorder.from_env(), install_signals=True
    )
    try:
        code = session.run()
    except Signalled as s:  # a signal in the instant before the safe stop ignored them
        session._safe_stop()
        code = 128 + s.signum
    session.recorder.close()
    try:
        sys.stdout.flush()
    except (BrokenPipeError, OSError, ValueError):
        # The reader is gone; keep interpreter shutdown from failing on the flush.
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        except OSError:
            pass
    return code
