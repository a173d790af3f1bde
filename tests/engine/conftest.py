"""Shared, session-scoped genset fixtures (steady states are the expensive part)."""

import pytest

from rempc.engine import Genset, afr_polytope, reduce


@pytest.fixture(scope="session")
def genset():
    return Genset()


@pytest.fixture(scope="session")
def optimal(genset):
    """Fuel-optimal steady states at 20, 40 and 57 kW."""
    return {p: genset.steady_state(p) for p in (20.0, 40.0, 57.0)}


@pytest.fixture(scope="session")
def reduced(genset, optimal):
    return reduce(genset, optimal[40.0])


@pytest.fixture(scope="session")
def afr(genset):
    return afr_polytope(genset)
