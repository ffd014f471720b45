"""Shared fixtures for the perception tests.

Real photographs live outside the repository, in ``../shared/data/real-images`` relative to the
project root (see that folder's README); tests that need them skip when it is absent.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from perception.tag.synthetic import make_tag_template

REAL_IMAGES = (Path(__file__).resolve().parents[2] / "../shared/data/real-images").resolve()


def real_image_dir(name: str) -> Path:
    """``REAL_IMAGES / name``, skipping the test when it is missing."""
    folder = REAL_IMAGES / name
    if not folder.is_dir():
        pytest.skip(f"real test images not available: {folder} is missing (see ../shared/data/real-images/README.md)")
    return folder


@pytest.fixture(scope="session")
def graf_dir() -> Path:
    return real_image_dir("graf")


@pytest.fixture(scope="session")
def chessboard_dir() -> Path:
    return real_image_dir("chessboard")


@pytest.fixture(scope="session")
def box_dir() -> Path:
    return real_image_dir("box")


@pytest.fixture(scope="session")
def tag_template() -> np.ndarray:
    """The synthetic 340x240 px (10 px/mm) label used by the synthetic tag tests."""
    return make_tag_template(340, 240, seed=0)
