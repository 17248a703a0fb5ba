"""Shared settings of the geoswim Python tests.

The tests import the *installed* wheel (scripts/test-python builds it and runs
pytest from the repository root, where the source package is not on sys.path).
"""

from __future__ import annotations

from hypothesis import settings

# No example database (it would write .hypothesis/ into the working directory),
# no deadline (the first call of a process is slower), a fixed example budget.
settings.register_profile("geoswim", database=None, deadline=None, max_examples=60)
settings.load_profile("geoswim")
