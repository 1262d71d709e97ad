import os
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture
def repo_root():
    return ROOT


@pytest.fixture
def glide_binary():
    """The glide command line (GLIDE_BIN, else the workspace's release build)."""
    path = pathlib.Path(os.environ.get("GLIDE_BIN", ROOT / "target" / "release" / "glide"))
    if not path.exists():
        pytest.fail(f"{path}: build it with `cargo build --release -p glide-trainer` or set GLIDE_BIN")
    return path
