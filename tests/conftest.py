import gc
import os

# single-threaded LAPACK for the small test matrices, as the CLI (see rotorjax/__init__.py):
# on a shared, loaded machine OpenBLAS's threads slow a small solve down by 100x and more
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import jax
import pytest

# in-process CLI tests must not write compiled programs into the user's ~/.cache
os.environ["ROTORJAX_CACHE_DIR"] = "off"

jax.config.update("jax_enable_x64", True)

import rotorjax  # noqa: E402  (leaves x64 as set here: rotorjax._float64)


@pytest.fixture(scope="session")
def acww():
    return rotorjax.examples.acww1000()


@pytest.fixture(autouse=True, scope="module")
def _release_compiled_programs():
    """Drop each test module's compiled programs when it ends.

    The suite compiles several thousand XLA programs; kept for the whole session they grow
    the one pytest process by gigabytes (the CI run once aborted inside XLA's compiler late
    in the run).  Programs are rarely shared across modules, so this costs little time.
    """
    yield
    jax.clear_caches()
    gc.collect()
