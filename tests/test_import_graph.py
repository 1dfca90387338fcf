"""The import graph of velkin's three packages, read from their sources (every import statement, the ones inside
functions too, as an import done late still closes a circle): no circle anywhere, the layers point one way
(velkin_nodes -> velkin_msgs_adapters -> velkin_core) and the analysis library imports nothing of the command line
(velkin_nodes.commands -> velkin_nodes.analysis only). importlib.import_module calls (the CLI's subcommand table)
are not statements and not counted."""

import ast
import pathlib

import velkin_core
import velkin_msgs_adapters
import velkin_nodes

PACKAGES = (velkin_core, velkin_msgs_adapters, velkin_nodes)


def modules():
    """{dotted module name: source path} of every module of the three packages (a package is its __init__)."""
    found = {}
    for package in PACKAGES:
        root = pathlib.Path(package.__file__).parent
        for path in root.rglob("*.py"):
            parts = (package.__name__,) + path.relative_to(root).with_suffix("").parts
            found[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return found


def imports_of(name, path, known):
    """The velkin modules the module ``name`` imports: for ``from X import n``, X.n when that is a module, else X."""

    def known_prefix(dotted):
        parts = dotted.split(".")
        for k in range(len(parts), 0, -1):
            if ".".join(parts[:k]) in known:
                return ".".join(parts[:k])
        return None

    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            targets = [known_prefix(a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                base = ".".join(up + ([base] if base else []))
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in known else known_prefix(base) for a in node.names]
        else:
            continue
        yield from (t for t in targets if t is not None and t != name)


def graph():
    known = modules()
    return {name: set(imports_of(name, path, known)) for name, path in known.items()}


def circles(edges):
    """The strongly connected components of more than one module (Tarjan's algorithm, iterative)."""
    index, low, on_stack, stack, found, counter = {}, {}, set(), [], [], [0]
    for start in sorted(edges):
        if start in index:
            continue
        work = [(start, iter(sorted(edges[start])))]
        index[start] = low[start] = counter[0]
        counter[0] += 1
        stack.append(start)
        on_stack.add(start)
        while work:
            v, children = work[-1]
            w = next(children, None)
            if w is None:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    component = set()
                    while True:
                        u = stack.pop()
                        on_stack.discard(u)
                        component.add(u)
                        if u == v:
                            break
                    if len(component) > 1:
                        found.append(sorted(component))
            elif w not in index:
                index[w] = low[w] = counter[0]
                counter[0] += 1
                stack.append(w)
                on_stack.add(w)
                work.append((w, iter(sorted(edges.get(w, ())))))
            elif w in on_stack:
                low[v] = min(low[v], index[w])
    return found


def test_the_graph_is_read_and_the_circle_finder_finds_circles():
    edges = graph()
    assert "velkin_nodes.analysis.bag" in edges["velkin_nodes.commands.analyze"]
    assert "velkin_nodes.analysis.fleet" in edges["velkin_nodes.commands.analyze"]  # imported inside run()
    assert "velkin_core.chain" in edges["velkin_core.kinematics"]
    assert circles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert circles({"a": {"b"}, "b": set()}) == []


def test_no_circle_of_imports():
    assert circles(graph()) == []


def test_the_layers_point_one_way():
    below = {"velkin_core": (), "velkin_msgs_adapters": ("velkin_core",), "velkin_nodes": ("velkin_core", "velkin_msgs_adapters")}
    upward = {
        f"{a} -> {b}"
        for a, targets in graph().items()
        for b in targets
        if b.split(".")[0] != a.split(".")[0] and b.split(".")[0] not in below[a.split(".")[0]]
    }
    assert not upward, upward


def test_the_analysis_library_imports_nothing_of_the_command_line():
    back = {
        f"{a} -> {b}"
        for a, targets in graph().items()
        if a.startswith("velkin_nodes.analysis")
        for b in targets
        if b.startswith("velkin_nodes.commands") or b == "velkin_nodes.cli"
    }
    assert not back, back
