"""Test settings and fixtures: the hypothesis profile and the built-in test-bed.

The random robots and matrices are in :mod:`strategies` (import them from there;
this file is not meant to be imported).
"""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, settings

from flexjoint.model import FlexibleJointRobot, load_model

settings.register_profile(
    "flexjoint",
    max_examples=40,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
settings.load_profile("flexjoint")


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption(
        "--fuzz-cases",
        type=int,
        default=None,
        help="cases of the CLI fuzz campaign (tests/test_fuzz.py), spread over the input kinds; default: the CI share",
    )


@pytest.fixture(scope="session")
def testbed() -> FlexibleJointRobot:
    """The built-in coupled joint 4-5 test-bed ([LeTien2007], Table I)."""
    return load_model("testbed-45")
