"""Shared test helpers and fixtures."""

import signal


def pytest_configure(config):
    # A runner that starts pytest as a background job of a script (``make test &``) hands it
    # SIGINT ignored, and every child process would inherit that: the Ctrl-C tests could not
    # interrupt anything. A handled signal is reset to the default in an exec'd child.
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
