"""Every docstring example of the packages runs as a doctest (one that needs a running
service says so with ``+SKIP``)."""
import doctest
import importlib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("planner_core", "planner_client", "planner_cli", "planner_bench", "app")


def modules_with_examples() -> list[str]:
    out = []
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            if ">>>" in path.read_text():
                rel = path.relative_to(ROOT).with_suffix("")
                parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
                out.append(".".join(parts))
    return out


def test_the_examples_are_found():
    assert {"planner_core", "planner_core.fleet", "planner_client"} <= set(modules_with_examples())


@pytest.mark.parametrize("name", modules_with_examples())
def test_docstring_examples(name):
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    assert result.failed == 0
    assert result.attempted > 0, f"{name} has examples but none ran"


def test_the_readme_session_example_runs():
    """The README's in-process fleet session, as written: it steps and its state reloads."""
    import re
    import orjson
    blocks = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), re.S)
    code = next(b for b in blocks if "FleetSession.create" in b)
    scope: dict = {}
    exec(compile(code, "README.md", "exec"), scope)
    answer = orjson.loads(scope["answer"])
    assert [r["id"] for r in answer["robots"]] == ["a", "b"]
    assert answer["assigned"] == [{"errand": "e1", "robot": "b"}]
    again = scope["FleetSession"].loads(scope["state"])
    assert again.next_step == 1 and again.errands["e1"].status == "assigned"
