"""The workspaces behind the one-line functions (``jacobian(robot, q)``, ``rnea(robot, q, qd, qdd)``, ...): one per
robot, kind and thread, made on first use.

A call without ``workspace=`` computes in the calling thread's workspace of its robot (``mine``) and returns a new
array. Threads never share scratch (the kernels release the GIL, so they do run at once) and no lock is taken
(dict look-ups and stores are atomic). Scratch only matters during one kernel call and every result is a new
array, so a call re-entered in the same thread (a signal handler) cannot disturb another. The workspaces live in
``Robot.thread_workspaces`` ({thread ident: {key: workspace}}) and die with the robot; those of threads that
have ended are dropped when a workspace is made while ``KEEP`` or more threads' worth are kept.
"""

import threading

KEEP = 16
_ident = threading.get_ident


def mine(robot, key, make, *args):
    """The calling thread's workspace of ``robot`` under ``key``; ``make(robot, *args)`` on first use (its errors, bad
    arguments say, propagate before anything is kept)."""
    try:
        return robot.thread_workspaces[_ident()][key]
    except KeyError:
        return _keep(robot, key, make(robot, *args))


def _keep(robot, key, workspace):
    """``workspace``, kept as the calling thread's under ``key``, after dropping those of ended threads if many are kept."""
    by_thread = robot.thread_workspaces
    if len(by_thread) >= KEEP:
        alive = {thread.ident for thread in threading.enumerate()}
        for ident in list(by_thread):
            if ident not in alive:
                by_thread.pop(ident, None)
    by_thread.setdefault(_ident(), {})[key] = workspace
    return workspace
