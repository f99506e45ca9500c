"""Plain JSON values from what the core computes (numpy scalars and arrays, tuples, NaN).

The one sanitiser: the archive, the API, the CLI's files and the study reports all write
JSON through :func:`plain_json`, so a NaN never reaches a file or a browser as the
non-JSON token ``NaN``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def plain_json(value: Any) -> Any:
    """``value`` as plain JSON types: numpy scalars and arrays as Python numbers and lists,
    tuples as lists, mapping keys as strings, NaN and ±Inf as None (JSON has no such
    numbers). Anything else that JSON cannot hold raises TypeError."""
    if isinstance(value, dict):
        return {str(k): plain_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain_json(v) for v in value]
    if isinstance(value, (np.ndarray, np.generic)):
        return plain_json(value.tolist())
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if value is None or isinstance(value, (bool, int, str)):
        return value
    raise TypeError(f"{type(value).__name__} is not a JSON value")
