"""Framing and validation of ``ivntr.bridge/1``: newline-delimited JSON over stdin/stdout.

Everything that decides whether a line is a well-formed request lives here, so the session
loop and the backends see only validated values, and every refusal carries one of the
protocol's error codes. Validation is strict (unknown fields are refused): a Rust side that
drifts from the protocol should fail loudly in tests, not move a robot on a misread field.
"""

from __future__ import annotations

import json
import math
from typing import Any, Iterable, Mapping

from . import pose as posemath

PROTOCOL = "ivntr.bridge/1"

#: Every error code of the protocol.
CODES = frozenset(
    {
        "protocol",
        "bad_request",
        "sdk_missing",
        "unreachable",
        "auth",
        "estopped",
        "lease",
        "power",
        "connection",
        "timeout",
        "not_live",
        "faulted",
        "internal",
    }
)

#: Codes after which the session is faulted (only observe, stop and shutdown go on).
FAULT_CODES = frozenset({"estopped", "lease", "connection", "timeout"})

OPS = ("hello", "observe", "command", "shutdown")

#: Skill -> its own fields (besides ``op``, ``id``, ``skill``, ``duration_s``).
SKILLS: dict[str, tuple[str, ...]] = {
    "navigate": ("pose",),
    "move_hand": ("pose",),
    "stow": ("pose",),
    "gripper": ("open",),
    "grasp": ("object", "object_in_hand"),
    "release": ("object", "object_in_body"),
    "capture": ("object",),
    "stop": (),
}

#: Skills that move the robot (refused with ``not_live`` in a dry run).
MOTION_SKILLS = frozenset({"navigate", "move_hand", "stow", "gripper", "grasp", "release"})

#: ``duration_s`` of a ``stop`` that gives none.
DEFAULT_STOP_DURATION_S = 2.0

#: How far from unit length a quaternion may be before it is refused (it is normalised).
QUAT_TOLERANCE = 1e-3

MAX_U64 = 2**64 - 1


class BridgeError(Exception):
    """An error answered to the Rust side as ``{"ok": false, "error": {code, message}}``."""

    def __init__(self, code: str, message: str) -> None:
        assert code in CODES, code
        super().__init__(f"{code}: {message}")
        self.code = code
        self.message = message


# ---------------------------------------------------------------------------- framing


def _reject_constant(name: str) -> Any:
    raise ValueError(f"{name} is not JSON")


def parse_line(line: bytes) -> tuple[int | None, dict[str, Any]]:
    """Decode one request line into ``(id, request)``.

    Raises ``(id, BridgeError)`` packed as :class:`RequestError` when the line is not a
    request; the id is ``None`` unless the line was an object with a valid ``id``.
    """
    try:
        text = line.decode("utf-8")
        obj = json.loads(text, parse_constant=_reject_constant)
    except (UnicodeDecodeError, ValueError) as e:
        raise RequestError(None, BridgeError("bad_request", f"not a JSON line: {e}")) from None
    if not isinstance(obj, dict):
        raise RequestError(None, BridgeError("bad_request", "a request must be a JSON object"))
    rid = obj.get("id")
    if isinstance(rid, bool) or not isinstance(rid, int) or not 0 <= rid <= MAX_U64:
        raise RequestError(
            None, BridgeError("bad_request", "a request needs an `id`, an unsigned 64-bit integer")
        )
    op = obj.get("op")
    if not isinstance(op, str):
        raise RequestError(rid, BridgeError("bad_request", "a request needs an `op` string"))
    return rid, obj


class RequestError(Exception):
    """A line that could not be taken as a request, with the id to answer (or None)."""

    def __init__(self, rid: int | None, error: BridgeError) -> None:
        super().__init__(str(error))
        self.rid = rid
        self.error = error


def encode(obj: Mapping[str, Any]) -> bytes:
    """One response line: compact, deterministic JSON and a newline."""
    return (
        json.dumps(obj, separators=(",", ":"), ensure_ascii=False, allow_nan=False) + "\n"
    ).encode("utf-8")


def ok(rid: int, **fields: Any) -> dict[str, Any]:
    """A success response."""
    return {"id": rid, "ok": True, **fields}


def err(rid: int | None, code: str, message: str) -> dict[str, Any]:
    """A failure response."""
    return {"id": rid, "ok": False, "error": {"code": code, "message": message}}


# ---------------------------------------------------------------------------- fields


def bad(message: str) -> BridgeError:
    return BridgeError("bad_request", message)


def check_fields(obj: Mapping[str, Any], allowed: Iterable[str], where: str) -> None:
    """Refuse fields outside ``allowed``."""
    extra = sorted(set(obj) - set(allowed))
    if extra:
        raise bad(f"{where}: unknown field(s) {', '.join(map(repr, extra))}")


def require(obj: Mapping[str, Any], key: str, where: str) -> Any:
    if key not in obj:
        raise bad(f"{where}: missing field `{key}`")
    return obj[key]


def as_float(value: Any, what: str, lo: float | None = None, hi: float | None = None) -> float:
    """A finite JSON number within ``[lo, hi]``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise bad(f"{what}: expected a number, got {json.dumps(value)}")
    f = float(value)
    if not math.isfinite(f):
        raise bad(f"{what}: expected a finite number")
    if lo is not None and f < lo:
        raise bad(f"{what}: {f} is below {lo}")
    if hi is not None and f > hi:
        raise bad(f"{what}: {f} is above {hi}")
    return f


def as_int(value: Any, what: str, lo: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise bad(f"{what}: expected an integer, got {json.dumps(value)}")
    if lo is not None and value < lo:
        raise bad(f"{what}: {value} is below {lo}")
    return value


def as_str(value: Any, what: str) -> str:
    if not isinstance(value, str) or not value:
        raise bad(f"{what}: expected a non-empty string")
    return value


def as_bool(value: Any, what: str) -> bool:
    if not isinstance(value, bool):
        raise bad(f"{what}: expected true or false")
    return value


def as_pose(value: Any, what: str) -> posemath.Pose:
    """Seven finite numbers with a (nearly) unit quaternion, normalised exactly."""
    if not isinstance(value, list) or len(value) != 7:
        raise bad(f"{what}: a pose is an array of 7 numbers [x, y, z, qw, qx, qy, qz]")
    nums = [as_float(v, f"{what}[{i}]") for i, v in enumerate(value)]
    n = math.sqrt(sum(c * c for c in nums[3:7]))
    if abs(n - 1.0) > QUAT_TOLERANCE:
        raise bad(f"{what}: the quaternion has norm {n}, not 1")
    q = posemath.quat_normalize(nums[3:7]) if n != 1.0 else tuple(nums[3:7])
    return nums[0:3] + list(q)


def command_fields(req: Mapping[str, Any]) -> tuple[str, float, dict[str, Any]]:
    """Validate a ``command`` request: ``(skill, duration_s, skill fields)``."""
    skill = require(req, "skill", "command")
    if not isinstance(skill, str) or skill not in SKILLS:
        raise bad(f"command: unknown skill {json.dumps(skill)} (known: {', '.join(SKILLS)})")
    own = SKILLS[skill]
    check_fields(req, ("id", "op", "skill", "duration_s", *own), f"command {skill}")
    if skill == "stop" and "duration_s" not in req:
        duration = DEFAULT_STOP_DURATION_S
    else:
        duration = as_float(require(req, "duration_s", f"command {skill}"), "duration_s", lo=0.0)
        if duration <= 0.0:
            raise bad("duration_s: must be positive")
    args: dict[str, Any] = {}
    for key in own:
        value = require(req, key, f"command {skill}")
        if key in ("pose", "object_in_hand", "object_in_body"):
            args[key] = as_pose(value, key)
        elif key == "open":
            args[key] = as_float(value, "open", 0.0, 1.0)
        elif key == "object":
            args[key] = as_str(value, "object")
    return skill, duration, args
