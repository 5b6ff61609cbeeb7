from pathlib import Path

import numpy as np
import pytest

from gvc_pin import load_robot

ROOT = Path(__file__).resolve().parents[1]
YASUKAWA = ROOT / "robots" / "yasukawa.urdf"


@pytest.fixture(scope="session")
def yasukawa():
    return load_robot(YASUKAWA)


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)
