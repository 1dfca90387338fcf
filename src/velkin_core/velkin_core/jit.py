"""The one compiled backend of velkin_core: numba, with an on-disk cache that never stops an import.

Every hot path is a ``@kernel`` function: plain Python over float64 arrays, compiled by numba's
nopython mode the first time it is called with a given signature, and cached on disk so that the
next process loads the machine code instead of compiling it (``make setup`` fills the cache, see
``velkin_core.warmup``).

Where the cache goes (numba's own locators, tried in this order):

1. ``$NUMBA_CACHE_DIR`` when it is set;
2. ``__pycache__`` beside the source file, when that directory is writable (a source checkout, an
   editable install);
3. the per-user cache directory (``$XDG_CACHE_HOME/numba`` or ``~/.cache/numba``) when the package
   directory is read-only (a colcon install, system site-packages).

When none of them can be written, the kernel is compiled in memory for this process only: an
import never fails because a cache cannot be written.

A process that evaluates a formula once (the one-shot commands ``velkin jacobian``, ``fk`` and ``torque``) calls
``interpret_kernels()`` before it imports any kernel or makes a Robot (``records`` views a Robot's packed records
for the interpreted kernels): every kernel then stays the plain Python function it is written as, and numba is not
imported at all. Importing numba and loading cached machine code take several times
longer than interpreting a kernel once (benchmarks/bench_cli.py); the results are the same to the bit, as the
kernels do IEEE 754 arithmetic in the order written either way (tests/test_interpreted_kernels.py).
"""

import numpy as np

# Compiled code follows IEEE 754 exactly (no fastmath): results equal the formulas to the last bit
# that numpy would give, and NaN/inf checks stay meaningful.
_OPTIONS = {"nogil": True, "error_model": "numpy", "boundscheck": False}


_KERNELS = []  # every kernel's dispatcher, for ``compilations``
_interpreted = False


def interpret_kernels():
    """Leave every kernel defined from now on as plain Python (no numba), unless one is defined already.

    Returns whether kernels are interpreted in this process: False when a module with kernels was imported before
    (they are compiled, and stay so: one process never mixes the two).
    """
    global _interpreted
    _interpreted = _interpreted or not _KERNELS
    return _interpreted


def records(array):
    """A record array (model.CHAIN_DTYPE and rigid_body's) as the kernels take it: numba reads its fields as
    attributes of each record (``joint.axis``), and interpreted kernels do too through a ``numpy.recarray`` view."""
    return array.view(np.recarray) if _interpreted else array


def kernel(function=None, *, inline=False):
    """Compile ``function`` with numba (nopython, nogil), cached on disk where any cache can be written.

    ``@kernel(inline=True)`` marks a small helper that other kernels call: numba inlines its body into
    each caller (``inline="always"``), so that LLVM optimises across the call and no array reference
    counts are taken for it; it stays callable from Python as well.
    """
    if function is None:
        return lambda f: kernel(f, inline=inline)
    if _interpreted:
        return function
    import numba

    options = dict(_OPTIONS, inline="always") if inline else _OPTIONS
    try:
        dispatcher = numba.njit(cache=True, **options)(function)
    except RuntimeError:  # numba: "cannot cache function ...: no locator available"
        dispatcher = numba.njit(cache=False, **options)(function)
    _KERNELS.append(dispatcher)
    return dispatcher


def compilations():
    """How many kernel specialisations this process has compiled so far instead of loading them from the cache
    (numba counts a cache miss as it starts compiling)."""
    return sum(sum(d.stats.cache_misses.values()) for d in _KERNELS)


def any_layout(array):
    """The numba type of ``array`` with any layout: a kernel compiled for it takes strided views as well (interpreted:
    ``array`` itself, an example value)."""
    if _interpreted:
        return array
    import numba

    return numba.typeof(array).copy(layout="A")


def specialization(dispatcher, *args):
    """The compiled form of a kernel for the types of ``args``, as a plain callable without numba's type dispatch.

    args: example values, or numba types (``any_layout``). Loads the code from the cache or compiles it now. It skips the per-call type resolution (about half of the
    call overhead, benchmarks/bench_kinematics.py), so it must only ever be called with arguments of
    exactly these types (dtype, dimensions, layout): workspaces use it on buffers they own and on
    inputs they have checked.
    """
    if _interpreted:
        return dispatcher
    import numba

    return dispatcher.compile(tuple(a if isinstance(a, numba.types.Type) else numba.typeof(a) for a in args))
