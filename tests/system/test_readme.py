"""Every code block of the README runs as written: each ``python`` block in a fresh
namespace from the checkout's root, and each ``bash`` command that uses the service
(``curl``) or the library (``planner plan``) against a real server, its URL the only
change. The two blocks that make a virtual environment (the service's and the tests'
command) are what CI itself runs (``.ci/run``)."""
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from tests.helpers.server import running_server

pytestmark = pytest.mark.slow
ROOT = Path(__file__).resolve().parents[2]
README = (ROOT / "README.md").read_text()
LOCAL = re.compile(r"(https?://)?(localhost|127\.0\.0\.1):8000")


def blocks(language: str) -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", README, re.S)


def commands(block: str) -> list[str]:
    """A bash block's commands (a line ending inside a quote goes on)."""
    out, pending = [], ""
    for line in block.splitlines():
        pending = f"{pending}\n{line}" if pending else line
        try:
            shlex.split(pending)
        except ValueError:        # an open quote: the command goes on
            continue
        if pending.strip():
            out.append(pending)
        pending = ""
    return out


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    with running_server(tmp_path_factory.mktemp("readme") / "data", warm_up="false") as (b, _):
        yield b


def test_the_readme_has_the_blocks_this_runs():
    assert len(blocks("python")) >= 5
    assert sum("venv" in b for b in blocks("bash")) == 2


@pytest.mark.parametrize("k", range(len(blocks("python"))))
def test_each_python_block_runs(k, base, monkeypatch):
    monkeypatch.chdir(ROOT)
    code = LOCAL.sub(base, blocks("python")[k])
    exec(compile(code, f"README.md python block {k}", "exec"), {})


def test_each_service_and_cli_command_runs(base, tmp_path):
    (tmp_path / "maps").symlink_to(ROOT / "maps")
    ran = 0
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}:{os.environ['PATH']}"}
    for block in blocks("bash"):
        for command in commands(block):
            if "venv" in command:
                continue
            assert command.startswith(("curl", "planner ")), command
            r = subprocess.run(["bash", "-c", LOCAL.sub(base, command) + " -f"
                                if command.startswith("curl") else command],
                               cwd=tmp_path, env=env, capture_output=True, text=True,
                               timeout=300)
            assert r.returncode == 0, (command, r.stdout[-500:], r.stderr[-500:])
            ran += 1
    assert ran >= 3
