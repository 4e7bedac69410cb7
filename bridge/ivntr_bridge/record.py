"""The robot-side call record: one JSON line per call, for tests to audit safety.

When ``IVNTR_BRIDGE_RECORD`` names a file, every robot-side call (lifecycle step, motion
command, stop, power off, lease return, injected fault) is appended to it as one JSON line
and flushed at once, so the record survives a crash (``os._exit``) or a SIGKILL up to the
last call made. The Rust tests read it to check e.g. that no motion followed a fault and
that the lease was returned on every exit path. Recording never raises: a broken record
file must not stop the bridge from making the robot safe.
"""

from __future__ import annotations

import json
import os
import sys
from typing import Any, IO

ENV = "IVNTR_BRIDGE_RECORD"


class Recorder:
    """Appends call records to a file (or nowhere when no path is given)."""

    def __init__(self, path: str | None) -> None:
        self.path = path or None
        self._file: IO[str] | None = None
        #: Every record written, in order (also kept in memory, for in-process tests).
        self.calls: list[dict[str, Any]] = []
        if self.path:
            try:
                self._file = open(self.path, "a", encoding="utf-8")
            except OSError as e:
                print(f"ivntr-bridge: cannot open record file {self.path}: {e}", file=sys.stderr)

    @classmethod
    def from_env(cls) -> "Recorder":
        return cls(os.environ.get(ENV))

    def record(self, call: str, **fields: Any) -> None:
        entry = {"call": call, **fields}
        self.calls.append(entry)
        if self._file is None:
            return
        try:
            self._file.write(json.dumps(entry, separators=(",", ":")) + "\n")
            self._file.flush()
        except (OSError, ValueError) as e:
            print(f"ivntr-bridge: cannot write record: {e}", file=sys.stderr)

    def close(self) -> None:
        if self._file is not None:
            try:
                self._file.close()
            except OSError:
                pass
            self._file = None
