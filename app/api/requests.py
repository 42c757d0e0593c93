"""Request parsing shared by the views: a JSON object body or a clear 400."""

from __future__ import annotations

import base64
import json
from typing import Any

import numpy as np
from flask import request

from app.errors import ApiError
from latte.store import check_user


def _reject_constant(name: str) -> None:
    raise ValueError(f"{name} is not a number JSON allows")


MAX_DEPTH = 16  # nesting of a request body: a box's attributes are the deepest part of any route's


def _depth_within(data: Any, limit: int) -> bool:
    """Whether ``data`` nests at most ``limit`` lists and objects deep (checked without recursion)."""
    stack = [(data, 1)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, dict | list):
            if depth > limit:
                return False
            stack.extend((child, depth + 1) for child in (item.values() if isinstance(item, dict) else item))
    return True


def json_object() -> dict[str, Any]:
    """Return the request body as a JSON object; NaN and Infinity literals and bodies nested more
    than :data:`MAX_DEPTH` deep are refused."""
    if not request.is_json:
        raise ApiError(400, "bad_request", "send a JSON body with Content-Type: application/json")
    raw = request.get_data(cache=True)
    try:
        data = json.loads(raw, parse_constant=_reject_constant)
    except (ValueError, UnicodeDecodeError) as exc:
        raise ApiError(400, "bad_request", f"malformed JSON: {exc}") from None
    except RecursionError:
        data = None
    if data is None or not _depth_within(data, MAX_DEPTH):
        raise ApiError(400, "bad_request", f"the body nests deeper than {MAX_DEPTH} levels") from None
    if not isinstance(data, dict):
        raise ApiError(400, "bad_request", f"the body must be a JSON object, got {type(data).__name__}")
    return data


def request_user() -> str | None:
    """The annotator the request names (``X-Latte-User``), checked; None without one."""
    name = request.headers.get("X-Latte-User")
    return None if name is None or name == "" else check_user(name)


def require(data: dict[str, Any], key: str) -> Any:
    if key not in data:
        raise ApiError(400, "bad_request", f"missing field {key!r}")
    return data[key]


def revision_of(data: dict[str, Any], key: str = "revision") -> int:
    """The revision a request names under ``key`` (a whole number >= 0; 400 otherwise or where it is missing)."""
    value = require(data, key)
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise ApiError(400, "bad_request", f"{key} must be a non-negative integer, got {value!r:.40}")
    return value


def int32_base64(values: np.ndarray) -> str:
    """Per-point ids as base64 of little-endian int32 (N): 4 bytes a point instead of a JSON list."""
    return base64.b64encode(np.ascontiguousarray(values, dtype="<i4").tobytes()).decode()


def camera_of(ref, value):
    """The frame ``ref`` seen by the camera a request names (``camera``: one of the frame's camera
    names; absent or null: its first camera); 400 for a value that is no name, 404 for an unknown one."""
    if value is not None and not isinstance(value, str):
        raise ApiError(400, "bad_request", f"camera must be a camera's name, got {type(value).__name__}")
    return ref.camera(value or None)
