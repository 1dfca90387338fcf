"""Kernel warm-up: what a node gets from ``KERNELS``: its compiled kernels loaded before its first subscription.

A node names the velkin_core.warmup.PARTS it runs in ``KERNELS``; its first ``create_subscription`` loads them from
the kernel cache (silent) or compiles them (a cold cache: one line while it happens, one with how long it took),
so no input meets a compiling kernel.
"""

import threading

from velkin_core.jit import compilations
from velkin_core.warmup import warm_up

COMPILE_POLL = 0.2  # s between two looks at whether the kernel warm-up is compiling (a cold cache)


class KernelWarmUp:
    """The warm-up part of VelkinNode (a mixin, before rclpy's Node: it wraps create_subscription)."""

    #: velkin_core.warmup.PARTS whose compiled kernels the node runs: loaded (or compiled) before it subscribes.
    KERNELS = ()
    _kernels_warm = False

    def create_subscription(self, *args, **kwargs):
        """rclpy's create_subscription, once the node's kernels are warm: no input meets a compiling kernel."""
        self._warm_kernels()
        return super().create_subscription(*args, **kwargs)

    def _warm_kernels(self):
        """Load the node's compiled kernels (KERNELS) from the cache, once: silent when they are all there. Where the
        cache is cold they compile, and one line says so while it happens, another how long it took."""
        if self._kernels_warm or not self.KERNELS:
            return
        self._kernels_warm = True
        parts = ", ".join(self.KERNELS)
        before, done = compilations(), threading.Event()

        def notice():  # a thread: the warm-up below holds the GIL only in slices
            while not done.wait(COMPILE_POLL):
                if compilations() > before:
                    self.get_logger().info(f"velkin_core kernels ({parts}) are not in the cache: compiling them (up to a "
                                           "minute; the next start loads them)")
                    return

        watcher = threading.Thread(target=notice, daemon=True)
        watcher.start()
        seconds = warm_up(parts=self.KERNELS)
        done.set()
        watcher.join()
        compiled = compilations() - before
        if compiled:
            self.get_logger().info(f"velkin_core kernels ({parts}): {compiled} compiled in {seconds:.1f} s and cached")
