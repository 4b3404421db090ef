from pathlib import Path

import pytest

DATASETS = Path(__file__).resolve().parents[1].parent / "shared" / "datasets"


@pytest.fixture
def datasets() -> Path:
    if not (DATASETS / "aces" / "aces.clf").exists():
        pytest.skip(f"Freiburg datasets not found in {DATASETS} (they live in ../shared/datasets)")
    return DATASETS
