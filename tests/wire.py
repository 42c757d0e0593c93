"""How the API sends per-point ids (base64 of little-endian int32), read back for the tests."""

import base64

import numpy as np


def ids(encoded: str) -> np.ndarray:
    """(N,) int32 from the API's base64 encoding."""
    return np.frombuffer(base64.b64decode(encoded), dtype="<i4")
