"""Fixtures shared by every test package; helpers live in ``tests.helpers``."""
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
MOVINGAI = ROOT.parent / "shared" / "movingai"


@pytest.fixture(scope="session")
def movingai_dir():
    if not MOVINGAI.is_dir():
        pytest.skip("../shared/movingai is not beside the repository")
    return MOVINGAI
