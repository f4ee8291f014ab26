"""Deployed agent runners driven together in one test process."""

import threading


def run_together(runners, timeout_s: float = 120.0) -> None:
    """Run each runner in its own thread; fail the test if one raised or did not finish."""
    errors = []

    def run(runner):
        try:
            runner.run()
        except BaseException as exc:  # reported below, in the test's thread
            errors.append(exc)

    threads = [threading.Thread(target=run, args=(r,)) for r in runners]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout_s)
    assert not errors and not any(t.is_alive() for t in threads), errors
