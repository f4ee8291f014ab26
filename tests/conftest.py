"""Shared test helpers and fixtures."""

import signal

import pytest

BLAS_LIMIT = pytest.StashKey[object]()


def pytest_configure(config):
    # A runner that starts pytest as a background job of a script (``make test &``) hands it
    # SIGINT ignored, and every child process would inherit that: the Ctrl-C tests could not
    # interrupt anything. A handled signal is reset to the default in an exec'd child.
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    # One BLAS thread, as simulate, the agents and campaign workers run: the tests' small
    # matrices (Kalman gains, the deck predictor's refits) ran ~2× slower threaded here.
    from dmpc_codegen.sim.simulator import single_threaded_blas

    config.stash[BLAS_LIMIT] = single_threaded_blas()


@pytest.fixture(scope="session")
def landing_pool():
    """Two spawned worker processes for tests that fly many independent landings: CI has two
    cores and pytest keeps one busy. Each landing is deterministic, so where it is flown does
    not change its result."""
    from dmpc_codegen.campaign.runner import local_pool

    with local_pool(2) as pool:
        yield pool
