"""Shared pytest configuration: the hypothesis profiles of the fuzz tests.

* ``ci`` (the default): a bounded run, so that the suite stays fast;
* ``long``: ``TDSMC_FUZZ_EXAMPLES`` examples per fuzz test (default 10000), for
  ``scripts/fuzz.py``.

Select one with the environment variable ``HYPOTHESIS_PROFILE`` or pytest's
``--hypothesis-profile`` option (which wins).
"""

from __future__ import annotations

import os

from hypothesis import HealthCheck, settings

_SLOW_OK = [HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much]

settings.register_profile(
    "ci", max_examples=60, deadline=None, suppress_health_check=_SLOW_OK, print_blob=True
)
settings.register_profile(
    "long",
    max_examples=int(os.environ.get("TDSMC_FUZZ_EXAMPLES", "10000")),
    deadline=None,
    suppress_health_check=_SLOW_OK,
    print_blob=True,
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
