"""The pins: requirements.txt is what velkin runs on (make setup, make demo), closed under the requirements of what it
pins; requirements-test.txt adds the tests' and the benchmarks' own (make test, make bench). Every package is pinned
exactly once, with ==. Read against the metadata of the packages installed in this environment."""

import importlib.metadata
import pathlib

from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

ROOT = pathlib.Path(__file__).resolve().parent.parent
PACKAGES = ("velkin_core", "velkin_msgs_adapters", "velkin_nodes")


def pins(name):
    """{canonical name: version} of a requirements file; every line a comment or NAME==VERSION."""
    found = {}
    for line in (ROOT / name).read_text().splitlines():
        if line.strip() and not line.startswith("#"):
            req = Requirement(line)
            (spec,) = req.specifier
            assert spec.operator == "==" and not req.marker and not req.extras, line
            key = canonicalize_name(req.name)
            assert key not in found, f"{name}: {req.name} pinned twice"
            found[key] = spec.version
    return found


def requirements_of(name):
    """The canonical names an installed distribution requires (its markers evaluated here, no extras)."""
    out = set()
    for text in importlib.metadata.distribution(name).requires or []:
        req = Requirement(text)
        if req.marker is None or req.marker.evaluate({"extra": ""}):
            out.add(canonicalize_name(req.name))
    return out


def test_each_package_is_pinned_once_across_the_two_files():
    runtime, test = pins("requirements.txt"), pins("requirements-test.txt")
    assert set(runtime) & set(test) == set()


def test_the_runtime_pins_hold_everything_they_and_the_three_packages_require():
    runtime = pins("requirements.txt")
    missing = {
        f"{name} needs {need}"
        for name in list(runtime) + list(PACKAGES)
        for need in requirements_of(name)
        if need not in runtime and need not in {canonicalize_name(p) for p in PACKAGES}
    }
    assert not missing, sorted(missing)


def test_the_test_pins_hold_what_they_require_beyond_the_runtime_pins():
    runtime, test = pins("requirements.txt"), pins("requirements-test.txt")
    missing = {f"{name} needs {need}" for name in test for need in requirements_of(name) if need not in set(runtime) | set(test)}
    assert not missing, sorted(missing)


def test_the_runtime_pins_have_no_test_runner_oracle_or_build_tool():
    runtime = pins("requirements.txt")
    assert not {"pytest", "hypothesis", "pin", "libpinocchio", "colcon-core", "coverage", "cryptography"} & set(runtime)


def test_the_installed_versions_are_the_pinned_ones():
    wrong = {
        f"{name}: pinned {version}, installed {importlib.metadata.version(name)}"
        for file in ("requirements.txt", "requirements-test.txt")
        for name, version in pins(file).items()
        if importlib.metadata.version(name) != version
    }
    assert not wrong, sorted(wrong)
