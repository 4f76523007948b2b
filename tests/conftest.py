
import matplotlib
import pytest

matplotlib.use("Agg")

import hisride  # noqa: E402

@pytest.fixture(scope="session")
def car():
    return hisride.typical()

@pytest.fixture(scope="session")
def fleet(car):
    return hisride.fleet(car)

