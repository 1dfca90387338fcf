"""JSON as velkin prints and writes it (every `velkin ... --json`, fleet.json): one object per text, non-finite
numbers as null (JSON has no inf or NaN), numpy arrays as lists and numpy scalars as plain numbers."""

import json
import math

import numpy as np


def json_text(obj):
    """``obj`` as JSON text; non-finite numbers become null (JSON has no inf), numpy values plain numbers."""
    return json.dumps(_finite(obj))


def print_json(obj):
    """One JSON object on stdout (json_text)."""
    print(json_text(obj))


def _finite(x):
    if isinstance(x, np.ndarray):
        return _finite(x.tolist())
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite(v) for v in x]
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    return x
