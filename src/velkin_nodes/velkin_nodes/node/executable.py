"""How a node executable runs: what a node's ``main()`` gets from ``run_node()``, and any spinner from ``make_executor()``.

``run_node`` is the whole life of the process: rclpy init, the node, the spin loop, SIGINT/SIGTERM, close,
destroy, shutdown, and the exit status (0; 2 for a model or parameter that cannot be used at start; 1 when the
shutdown hangs).
"""

import faulthandler
import gc
import os
import signal
import sys

import rclpy
from rclpy.exceptions import ParameterException

from velkin_core.errors import VelkinError

SHUTDOWN_TIMEOUT = 30.0  # s for close + destroy + shutdown before the watchdog ends a hung process (see run_node)


def make_executor(context=None):
    """rclpy.experimental.EventsExecutor (measured ~4x less time per message); VELKIN_EXECUTOR=single falls back."""
    if os.environ.get("VELKIN_EXECUTOR", "events").lower() != "single":
        try:
            from rclpy.experimental import EventsExecutor

            return EventsExecutor(context=context)
        except ImportError:  # older rclpy
            pass
    from rclpy.executors import SingleThreadedExecutor

    return SingleThreadedExecutor(context=context)


def run_node(node_class, args=None):
    """Entry point of a node executable: init, construct, spin until SIGINT/SIGTERM, close, shut down; exit status.

    A model or parameter that cannot be used at start prints one line on stderr and returns 2. SIGINT and SIGTERM
    only set a flag (Python handlers installed before rclpy.init, rclpy's own disabled): the spin loop ends
    between two callbacks, then the node is closed (the recorder's bag finalised) and destroyed while the context
    is still valid, and only then is the context shut down — so a signal at any moment, under any input load and
    with either executor, ends in status 0 without a traceback. Fast DDS can deadlock while it destroys a
    participant when several processes leave at once (its discovery thread against the destructor): after
    SHUTDOWN_TIMEOUT a watchdog outside the GIL (faulthandler) ends the process with status 1 and the stacks on
    stderr, instead of a hang. Everything that matters (the bag) is closed before that point.
    """
    from rclpy.impl.implementation_singleton import rclpy_implementation
    from rclpy.signals import SignalHandlerOptions

    stop = []
    previous = {sig: signal.signal(sig, lambda signum, _frame: stop.append(signum)) for sig in (signal.SIGINT, signal.SIGTERM)}
    node = executor = None
    try:
        try:
            rclpy.init(args=sys.argv if args is None else args, signal_handler_options=SignalHandlerOptions.NO)
        except rclpy_implementation.RCLError as e:  # e.g. a -p value rcl cannot parse, a missing --params-file
            print(f"{node_class.NODE_NAME}: error: {_one_line(e)}", file=sys.stderr)
            return 2
        try:
            node = node_class()
        except (VelkinError, ParameterException, ValueError) as e:
            print(f"{node_class.NODE_NAME}: error: {_one_line(e)}", file=sys.stderr)
            return 2
        executor = make_executor()
        executor.add_node(node)
        gc.freeze()  # the model, node and executor live for the whole run: keep them out of the GC's scans
        while not stop and node.context.ok():
            executor.spin_once(timeout_sec=0.1)
        return 0
    finally:
        if executor is not None:
            executor.shutdown()
        faulthandler.dump_traceback_later(SHUTDOWN_TIMEOUT, exit=True)
        if node is not None:
            try:
                node.close()
            finally:
                node.destroy_node()
        rclpy.try_shutdown()
        faulthandler.cancel_dump_traceback_later()
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _one_line(error):
    return " ".join(str(error).split())
