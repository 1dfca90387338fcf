"""Names a package re-exports from its modules, loaded on first use (PEP 562): importing the package, or one light
module of it, does not import the heavy ones (numba and the kernels, rclpy)."""

import importlib
import sys


def exports(package, modules):
    """(__getattr__, __dir__) for the package named ``package``: ``modules`` maps each re-exported name to the module
    of the package that defines it. A name is imported on first access and then kept in the package's namespace."""

    def __getattr__(name):
        if name not in modules:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(f".{modules[name]}", package), name)
        setattr(sys.modules[package], name, value)
        return value

    def __dir__():
        return sorted(set(vars(sys.modules[package])) | set(modules))

    return __getattr__, __dir__
