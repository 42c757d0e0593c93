"""Shared fixtures: real KITTI data (skipped with a reason when absent), synthetic data, the app."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from synthetic_data import SYN_FRAMES, SYN_SEED

from latte.synthetic import make_sequence, write_raw_sequence

REPO = Path(__file__).resolve().parents[1]
KITTI_DATA = Path(os.environ.get("LATTE_KITTI_DATA", REPO.parent / "shared" / "data"))


@pytest.fixture(autouse=True, scope="session")
def no_model_weights_from_this_machine(tmp_path_factory):
    """Tests see no torchvision cache and no weights variables of whoever runs them: every model is built here."""
    saved = {k: os.environ.pop(k) for k in ("LATTE_MASKRCNN_WEIGHTS", "LATTE_CLASSIFIER_WEIGHTS") if k in os.environ}
    old_home = os.environ.get("TORCH_HOME")
    os.environ["TORCH_HOME"] = str(tmp_path_factory.mktemp("torch_home"))
    yield
    os.environ.update(saved)
    if old_home is None:
        os.environ.pop("TORCH_HOME")
    else:
        os.environ["TORCH_HOME"] = old_home


@pytest.fixture(scope="session")
def kitti_data() -> Path:
    """The real KITTI frames beside the project (``LATTE_KITTI_DATA`` overrides)."""
    if not (KITTI_DATA / "kitti" / "object" / "training" / "velodyne").is_dir():
        pytest.skip(f"real KITTI data not found at {KITTI_DATA} (set LATTE_KITTI_DATA)")
    return KITTI_DATA


@pytest.fixture(scope="session")
def kitti_object(kitti_data: Path) -> Path:
    return kitti_data / "kitti" / "object" / "training"


@pytest.fixture(scope="session")
def synthetic_root(tmp_path_factory) -> Path:
    """A 3-frame synthetic recording in the KITTI raw layout, with truth files."""
    root = tmp_path_factory.mktemp("synthetic")
    write_raw_sequence(make_sequence(seed=SYN_SEED, n_frames=SYN_FRAMES), root, date="2000_01_01", drive=3)
    return root



@pytest.fixture()
def app(synthetic_root: Path, tmp_path: Path):
    from app import create_app

    return create_app({"DATA_DIR": str(synthetic_root), "ANNOTATIONS_DIR": str(tmp_path / "annotations"),
                       "TESTING": True})


@pytest.fixture()
def client(app):
    """Real HTTP to the production server (waitress) serving ``app``, as `latte serve` runs it."""
    from http_client import HttpClient

    client = HttpClient(app)
    yield client
    client.close()
