"""The import graph (grimp, which import-linter is built on), with the imports inside
functions: no cycle anywhere in the project's packages, and the arrows point one way —
planner_core imports nothing of the service, the CLI, the benchmarks or the client."""
import pytest

grimp = pytest.importorskip("grimp")

PACKAGES = ("app", "planner_core", "planner_cli", "planner_bench", "planner_client")


@pytest.fixture(scope="module")
def graph():
    return grimp.build_graph(*PACKAGES)


def test_no_import_cycle(graph):
    cycles = []
    for module in sorted(graph.modules):
        for imported in sorted(graph.find_modules_directly_imported_by(module)):
            back = graph.find_shortest_chain(importer=imported, imported=module)
            if back is not None:
                cycles.append((module,) + tuple(back))
    assert not cycles, "\n".join(" -> ".join(c) for c in cycles[:10])


@pytest.mark.parametrize("upper", ["app", "planner_cli", "planner_bench", "planner_client"])
def test_the_library_imports_nothing_above_it(graph, upper):
    assert not graph.chain_exists(importer="planner_core", imported=upper, as_packages=True)
