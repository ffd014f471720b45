"""Shared fixtures for the perception tests.

Real photographs: OpenCV's chessboard and box samples are in the repository
(``tests/data/real-images``, Apache-2.0, see its README). The graffiti set has no clear licence
and stays outside, in ``../shared/data/real-images/graf`` beside the checkout; tests that need
it skip, saying so, when it is absent.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from perception.tag.synthetic import make_tag_template

REPO = Path(__file__).resolve().parents[2]
#: OpenCV's samples, in the repository
REAL_IMAGES = REPO / "tests" / "data" / "real-images"
#: the graffiti set, outside the repository (unclear licence)
SHARED_IMAGES = (REPO / "../shared/data/real-images").resolve()


@pytest.fixture(scope="session")
def graf_dir() -> Path:
    """``../shared/data/real-images/graf``; the test skips when it is absent."""
    folder = SHARED_IMAGES / "graf"
    if not folder.is_dir():
        pytest.skip(f"the graffiti photos are not in the repository (unclear licence) and {folder} is absent: "
                    "put the set there to run this test (see tests/data/real-images/README.md)")
    return folder


@pytest.fixture(scope="session")
def chessboard_dir() -> Path:
    return REAL_IMAGES / "chessboard"


@pytest.fixture(scope="session")
def box_dir() -> Path:
    return REAL_IMAGES / "box"


@pytest.fixture(scope="session")
def tag_template() -> np.ndarray:
    """The synthetic 340x240 px (10 px/mm) label used by the synthetic tag tests."""
    return make_tag_template(340, 240, seed=0)
