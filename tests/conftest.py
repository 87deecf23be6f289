"""Suite options: ``--run-slow`` also runs the tests marked ``slow`` (minutes each).

The default run (the README's test command, run by ``.ci/run``) stays under 10 minutes on 2
cores; a slow test says in its marker why it is slow and what it measured when last run.
"""

from __future__ import annotations

import pytest


def pytest_addoption(parser):
    parser.addoption("--run-slow", action="store_true", default=False,
                     help="also run the tests marked slow")


def pytest_configure(config):
    config.addinivalue_line("markers", "slow(reason): minutes per test; run with --run-slow")


def pytest_collection_modifyitems(config, items):
    if config.getoption("--run-slow"):
        return
    for item in items:
        marker = item.get_closest_marker("slow")
        if marker is not None:
            why = marker.kwargs.get("reason") or (marker.args[0] if marker.args else "slow")
            item.add_marker(pytest.mark.skip(reason=f"slow ({why}); run with --run-slow"))
