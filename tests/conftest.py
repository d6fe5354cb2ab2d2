"""Suite-wide collection order.

``make test`` runs the files over two pytest-xdist workers, a file to a worker
(``--dist loadfile``), handed out in collection order. The files marked
``start_first`` take most of the suite's time, so they are collected first: the
workers then end together instead of one waiting on a long file that started last.
"""

from __future__ import annotations


def pytest_collection_modifyitems(config, items):
    items.sort(key=lambda item: item.get_closest_marker("start_first") is None)  # stable: order kept otherwise
