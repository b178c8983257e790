"""The Cyclone XML the sessions and tools use: the loopback file for ROS 2 tools, and the DDS Security
plugins named in full for the secure binding."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from wingtunnel.transport.cyclone_config import (
    TOOLS_CONFIG_ENV,
    CycloneConfig,
    loopback_config,
    security_xml,
    tools_config,
)

NS = "{https://cdds.io/config}"


def test_tools_config_is_the_sessions_loopback_configuration(tmp_path: Path,
                                                              monkeypatch: pytest.MonkeyPatch) -> None:
    """What ``wingtunnel session`` prints for ROS 2 tools is the file every session process is configured
    with: loopback only, no multicast, peer 127.0.0.1 (one source: :func:`loopback_config`)."""
    target = tmp_path / "cache" / "lo.xml"
    monkeypatch.setenv(TOOLS_CONFIG_ENV, str(target))
    path = tools_config()
    assert path == target.resolve()
    assert path.read_text(encoding="utf-8") == loopback_config().xml()
    root = ET.parse(path).getroot()
    assert [i.get("name") for i in root.iter(f"{NS}NetworkInterface")] == ["lo"]
    assert root.findtext(f"{NS}Domain/{NS}General/{NS}AllowMulticast") == "false"
    assert [p.get("address") for p in root.iter(f"{NS}Peer")] == ["127.0.0.1"]
    path.write_text("<stale/>", encoding="utf-8")
    assert tools_config() == path and path.read_text(encoding="utf-8") == loopback_config().xml()
    (tmp_path / "file").write_text("x")
    monkeypatch.setenv(TOOLS_CONFIG_ENV, str(tmp_path / "file" / "lo.xml"))  # a parent that is a file
    assert tools_config() is None


def test_security_plugins_are_named_in_full_when_their_directory_is_given(tmp_path: Path) -> None:
    """By bare name Cyclone looks the plugins up on the library path, where a sourced ROS 2 puts its own
    (linked against another libddsc: two Cyclones in one process, a crash). With ``plugin_dir`` each is
    that directory's ``libdds_security_<kind>.so``."""
    def paths(xml: str) -> list[str | None]:
        return [lib.get("path") for lib in ET.fromstring(f"<r>{xml}</r>").iter("Library")]

    assert paths(security_xml(tmp_path)) == ["dds_security_auth", "dds_security_ac", "dds_security_crypto"]
    plugins = tmp_path / "plugins"
    assert paths(security_xml(tmp_path, plugins)) == [
        f"{plugins.resolve()}/libdds_security_{k}.so" for k in ("auth", "ac", "crypto")]
    conf = CycloneConfig(security_dir=str(tmp_path), security_plugins=str(plugins))
    assert f"{plugins.resolve()}/libdds_security_auth.so" in conf.xml()
