"""The names and defaults that the API and the command line share, in plain Python: the `velkin` commands build
their options and help from them without loading numpy, numba or a kernel.

- ``FRAMES``: the frames a Jacobian is expressed in (velkin_core.kinematics).
- ``ROWS``: the six components of a twist, the rows of a Jacobian, [linear; angular] (velkin_core.singularity_classes).
- ``STATUSES``: the outcome of a Resolver step, indexed by the status codes of velkin_core.resolver_kernels.
- ``DAMPING_EPSILON``, ``DAMPING_LAMBDA_MAX``: the adaptive damping's defaults (velkin_core.resolver, statics.tip_wrench).
- ``RECORDING_SIGMA_THRESHOLD``, ``RECORDING_LIMIT_MARGIN``: the defaults of a recording's analysis
  (velkin_core.recording's SIGMA_THRESHOLD and LIMIT_MARGIN).
"""

FRAMES = ("base", "tool", "space")
ROWS = ("vx", "vy", "vz", "wx", "wy", "wz")
STATUSES = ("ok", "damped", "limited", "scaled")
DAMPING_EPSILON = 0.05
DAMPING_LAMBDA_MAX = 0.05
RECORDING_SIGMA_THRESHOLD = 0.05
RECORDING_LIMIT_MARGIN = 0.05
