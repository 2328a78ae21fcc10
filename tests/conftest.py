import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
MOVINGAI = ROOT.parent / "shared" / "movingai"
sys.path.insert(0, str(Path(__file__).resolve().parent))


@pytest.fixture(scope="session")
def movingai_dir():
    if not MOVINGAI.is_dir():
        pytest.skip("../shared/movingai is not beside the repository")
    return MOVINGAI


def read_scen(path):
    """MovingAI scenario rows: (start, goal, optimal length)."""
    out = []
    for line in Path(path).read_text().splitlines()[1:]:
        f = line.split("\t")
        if len(f) >= 9:
            out.append(((int(f[4]), int(f[5])), (int(f[6]), int(f[7])), float(f[8])))
    return out
