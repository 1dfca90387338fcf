"""Speed caps on a twist [v; w]: the whole twist scaled so that |v| <= max_linear and |w| <= max_angular.

The factor is s = min(1, max_linear / |v|, max_angular / |w|); scaling the whole 6-vector keeps its direction
(the screw axis and pitch of the motion). The norms are taken of the twist divided by its largest component m
(the scaled sum of squares of LAPACK's dnrm2), and the result is formed as (twist / m) (s m), so a finite twist
of any size, up to the largest double (1.8e308), is capped to a finite twist of the capped speed instead of
overflowing to |v| = inf and a factor of 0.
"""

import math

import numpy as np


def cap_twist(twist, max_linear, max_angular):
    """(capped twist (6,), factor s in [0, 1]) for a finite twist (6,) [v; w]: |v| <= max_linear, |w| <= max_angular.

    ``twist`` is returned unchanged (s = 1) when it is within both caps. Any frame: norms do not depend on the
    axes, and both parts refer to the same point. For a twist of ~1e308, s may be below the smallest normal
    double (it is only reported); the capped twist is exact to rounding.
    """
    t = np.asarray(twist, dtype=float)
    values = t.tolist()  # six Python floats: the arithmetic below costs ~1 us instead of ~10 us in numpy calls
    vx, vy, vz, wx, wy, wz = values
    if math.hypot(vx, vy, vz) <= max_linear and math.hypot(wx, wy, wz) <= max_angular:
        return t, 1.0  # within both caps, the common case (math.hypot neither overflows nor underflows in between)
    m = max(map(abs, values))
    if m == 0.0:
        return t, 1.0
    k = m  # s * m
    for part, cap in ((values[:3], max_linear), (values[3:], max_angular)):
        norm = math.hypot(*(c / m for c in part))  # of twist / m, every |component| <= 1: cannot overflow
        if norm * m > cap:  # |part of t| > cap; norm * m may be inf, the comparison still holds
            k = min(k, cap / norm)
    if k >= m:
        return t, 1.0
    return (t / m) * k, k / m
