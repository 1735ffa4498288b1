import os

import jax
import pytest

# in-process CLI tests must not write compiled programs into the user's ~/.cache
os.environ["ROTORJAX_CACHE_DIR"] = "off"

jax.config.update("jax_enable_x64", True)

import rotorjax  # noqa: E402  (enables x64 too)


@pytest.fixture(scope="session")
def acww():
    return rotorjax.examples.acww1000()
