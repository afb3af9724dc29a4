"""The package's imports go one way: each module imports only from its own layer or the
layers below (docs/design.md), function-local imports included, and no two modules
import each other, directly or round a loop.  The graph is grimp's (every import
statement of every module, wherever in the module it stands)."""

import grimp
import pytest

from p5cli.layers import LAYERS, layer_of


@pytest.fixture(scope="module")
def graph():
    return grimp.build_graph("p5cli", include_external_packages=False)


def upward_imports(graph) -> list[str]:
    """Every import of a module from a layer above its own."""
    out = []
    for m in sorted(graph.modules):
        for d in sorted(graph.find_modules_directly_imported_by(m)):
            if layer_of(d) > layer_of(m):
                out.append(f"{m} ({LAYERS[layer_of(m)][0]}) imports {d} ({LAYERS[layer_of(d)][0]})")
    return out


def import_loops(graph) -> list[list[str]]:
    """The sets of modules that import each other round a loop (Tarjan's strongly connected
    components with more than one module)."""
    edges = {m: set(graph.find_modules_directly_imported_by(m)) for m in graph.modules}
    index, low, stack, on, loops, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in edges[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = set()
            while True:
                w = stack.pop()
                on.discard(w)
                comp.add(w)
                if w == v:
                    break
            if len(comp) > 1:
                loops.append(sorted(comp))

    for m in sorted(edges):
        if m not in index:
            visit(m)
    return loops


def test_every_module_has_a_layer_and_imports_only_downwards(graph):
    assert upward_imports(graph) == []


def test_no_import_cycles(graph):
    assert import_loops(graph) == []


def test_the_checks_see_a_local_import_an_upward_one_and_a_loop(graph):
    """The graph holds function-local imports (the CLI imports the reproduction only inside
    its command), and the checks catch an experiment importing the report and a loop."""
    assert "p5cli.reproduce" in graph.find_modules_directly_imported_by("p5cli.cli.studies")
    g = grimp.ImportGraph()
    for m in ("p5cli.protocols.intercept", "p5cli.report", "p5cli.experiment", "p5cli.runner"):
        g.add_module(m)
    g.add_import(importer="p5cli.protocols.intercept", imported="p5cli.report")
    g.add_import(importer="p5cli.experiment", imported="p5cli.runner")
    g.add_import(importer="p5cli.runner", imported="p5cli.experiment")
    assert upward_imports(g) == ["p5cli.protocols.intercept (experiments) imports p5cli.report (presentation)"]
    assert import_loops(g) == [["p5cli.experiment", "p5cli.runner"]]


def test_no_module_is_over_450_lines():
    """A module that grows past 450 lines holds more than one job: split it (docs/design.md)."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[1] / "p5cli"
    long = {str(p.relative_to(root)): n for p in root.rglob("*.py") if (n := len(p.read_text().splitlines())) > 450}
    assert long == {}


def test_the_design_page_draws_every_module_under_its_layer():
    """docs/design.md's layer table is the one scripts/layers.py makes from the code: a new
    module, a moved one or a changed layer order shows there."""
    import importlib.util
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location("layers_script", root / "scripts" / "layers.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    block = script.table()
    assert "protocols.intercept.records" in block and "    foundation" in block
    assert block in (root / "docs" / "design.md").read_text(), "run python scripts/layers.py"


#: The strings outside protocols/ that equal an experiment's name, and why: each is the
#: thesis's table id "repeatability" or "timing" (thesis_tables.csv's table column), which
#: those experiments share as their names.
TABLE_IDS = {("p5cli/reference.py", "repeatability"), ("p5cli/identify/loss.py", "repeatability"),
             ("p5cli/report/studies.py", "repeatability"), ("p5cli/report/studies.py", "timing")}


def test_no_feature_names_an_experiment_outside_the_experiments():
    """A study, the report, the recorder or the CLI asks an experiment through the
    interface, never by its name: no string constant outside p5cli/protocols/ equals a
    registered experiment's name, but the thesis's table ids."""
    import ast
    from pathlib import Path

    from p5cli.protocols import EXPERIMENTS

    root = Path(__file__).resolve().parents[1]
    hits = set()
    for path in (root / "p5cli").rglob("*.py"):
        rel = path.relative_to(root).as_posix()
        if rel.startswith("p5cli/protocols/"):
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value in EXPERIMENTS:
                hits.add((rel, node.value))
    assert hits <= TABLE_IDS, sorted(hits - TABLE_IDS)
