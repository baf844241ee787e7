"""Shared pytest fixtures: analytic micro-scenes and the bundled object sets."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
FIXTURES = ROOT / "fixtures"


@pytest.fixture
def rng():
    return np.random.default_rng(0)


@pytest.fixture(scope="session")
def box():
    """A 10 x 10 x 5 cm box of 1 kg centred at the origin."""
    from suctionkit.mesh import create_box

    return create_box((0.1, 0.1, 0.05), mass_kg=1.0)


@pytest.fixture(scope="session")
def small_sphere():
    """A sphere of 5 mm radius: smaller than the 7.5 mm cup."""
    from suctionkit.mesh import create_sphere

    return create_sphere(0.005, subdivisions=3, mass_kg=0.01)


@pytest.fixture(scope="session")
def cup():
    """The paper's cup (h = 2r, kappa = 0.005): the analytic tests' numbers are derived from
    its constants, not from the calibrated defaults."""
    from suctionkit.cup import SuctionCup

    return SuctionCup.paper()
