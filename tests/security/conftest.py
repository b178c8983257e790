"""Fixtures of the security tests."""

from __future__ import annotations

import os
import random

import pytest


@pytest.fixture
def domain_id() -> int:
    """A private DDS domain id per test (110..230, clear of the defaults and of tests/transport's)."""
    return random.Random(os.getpid() * 7919 + random.randint(0, 10**6)).randint(110, 230)
