"""Shared test fixtures for hexleg.

``require_tool`` is the one rule for tests that need an outside program:
a person without it gets a skip that says how to install it; CI (CI=true)
gets a failure, so a missing tool can never pass unnoticed.
"""

import os
import shutil

import pytest


def require_tool(name, install):
    """Return the path of executable `name`; skip (fail under CI=true) if it is absent."""
    path = shutil.which(name)
    if path is None:
        message = f"{name} not found; install it with: {install}"
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(f"CI=true and {message}")
        pytest.skip(message)
    return path


@pytest.fixture(scope="session")
def rng_seed():
    """The one seed for randomised tests, so a failure reproduces."""
    return 20261213
