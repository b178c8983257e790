from __future__ import annotations

import os
import random
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))


@pytest.fixture
def domain_id() -> int:
    """A private DDS domain id per test (ROS allows 0..232; 100..230 keeps clear of the defaults)."""
    return random.Random(os.getpid() * 7919 + random.randint(0, 10**6)).randint(100, 230)


@pytest.fixture
def peer_env(tmp_path: Path) -> Iterator[dict[str, str]]:
    """Environment for runner subprocesses: test dir on PYTHONPATH, no inherited Cyclone/ROS settings."""
    env = dict(os.environ)
    for key in ("CYCLONEDDS_URI", "ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE"):
        env.pop(key, None)
    env["PYTHONPATH"] = os.pathsep.join([str(HERE), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    yield env


@pytest.fixture
def ros_env(domain_id: int, tmp_path: Path) -> Iterator[dict[str, str]]:
    """Point this process's (and ROS tools') Cyclone at the same loopback configuration as our peers."""
    from wingtunnel.transport.cyclone_config import dds_environment, loopback_config

    env = dds_environment(loopback_config(), domain_id, path=tmp_path / "cyclone.xml")
    keys = ("CYCLONEDDS_URI", "ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "RMW_IMPLEMENTATION")
    saved = {k: os.environ.get(k) for k in keys}
    for k in saved:
        os.environ[k] = env[k]
    try:
        yield env
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
