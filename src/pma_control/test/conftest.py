import numpy as np
import pytest

from pma_description import ShoulderModel


@pytest.fixture(scope="session")
def model():
    return ShoulderModel.load()


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)
