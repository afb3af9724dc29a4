import pytest

from p5cli.plant import Plant, load_spec


@pytest.fixture(scope="session")
def spec():
    return load_spec()


@pytest.fixture
def plant(spec):
    with Plant(seed=0, spec=spec) as p:
        yield p
