"""Idle workspaces of a robot, lent to the one-line functions (``jacobian(robot, q)``, ``rnea(robot, q, qd, qdd)``, ...).

A call without ``workspace=`` borrows one of its robot's workspaces (``borrow``), computes in its buffers, copies
the result out into a new array and appends the workspace back to its list. Each call in flight holds its own
workspace, so concurrent threads never share buffers (the kernels release the GIL), and no lock is taken:
``list.pop`` and ``list.append`` are atomic. The lists live in ``Robot.workspace_pools`` (key -> idle
workspaces), so they live and die with the robot; there are as many workspaces as calls ever ran at once.
"""


def borrow(robot, key, make, *args):
    """(idle, workspace): ``robot``'s list of idle workspaces under ``key`` and one taken from it, or ``make(robot,
    *args)`` when none is idle (the first call, or every other one busy in another thread). The caller appends the
    workspace back to ``idle`` when done with it. Errors of ``make`` (bad arguments) propagate before a list is made."""
    idle = robot.workspace_pools.get(key)
    if idle is not None:
        try:
            return idle, idle.pop()
        except IndexError:  # every workspace of this key is in use
            return idle, make(robot, *args)
    workspace = make(robot, *args)
    return robot.workspace_pools.setdefault(key, []), workspace
