"""The suite's Fast DDS discovery profile: what it sets, who gets it, and that Fast DDS reads it
without an error (Fast DDS's XML parser reports a malformed profile on stdout)."""

from __future__ import annotations

import subprocess
import sys
import xml.etree.ElementTree as ET

from impact_bringup.graph.discovery_profile import (
    PROFILE_VARIABLES,
    discovery_profile_path,
    with_discovery_profile,
)
from impact_bringup.graph.suite import default_env
from impact_common.testing import domain_env

NS = "{http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles}"


def _leaves(element: ET.Element, path: str = "") -> dict[str, str]:
    here = f"{path}/{element.tag.removeprefix(NS)}"
    children = list(element)
    if not children:
        return {here: (element.text or "").strip()}
    out: dict[str, str] = {}
    for child in children:
        out.update(_leaves(child, here))
    return out


def test_the_profile_sets_only_the_announcement_period():
    root = ET.parse(discovery_profile_path()).getroot()
    (participant,) = root.iter(f"{NS}participant")
    assert participant.get("is_default_profile") == "true"
    assert [p.tag for p in root.iter() if p.tag.endswith(("data_writer", "data_reader"))] == []
    prefix = "/participant/rtps/builtin/discovery_config/leaseAnnouncement"
    assert _leaves(participant) == {f"{prefix}/sec": "0", f"{prefix}/nanosec": "250000000"}


def test_both_variables_are_set_unless_the_user_names_a_profile():
    env = with_discovery_profile({})
    assert {name: env[name] for name in PROFILE_VARIABLES} == {
        name: str(discovery_profile_path()) for name in PROFILE_VARIABLES
    }
    for name in PROFILE_VARIABLES:  # either one of the user's: both left as they are
        assert with_discovery_profile({name: "/mine.xml"}) == {name: "/mine.xml"}


def test_the_nodes_environment_has_it(monkeypatch):
    for name in PROFILE_VARIABLES:
        monkeypatch.delenv(name, raising=False)
    assert default_env()[PROFILE_VARIABLES[0]] == str(discovery_profile_path())
    monkeypatch.setenv(PROFILE_VARIABLES[0], "/mine.xml")
    assert default_env()[PROFILE_VARIABLES[0]] == "/mine.xml"


def test_fast_dds_reads_it_without_an_error():
    env = domain_env(3)
    for name in PROFILE_VARIABLES:
        env.pop(name, None)
    with_discovery_profile(env)
    code = "import rclpy; rclpy.init(); rclpy.create_node('profile_check'); print('created')"
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, env=env
    )
    output = done.stdout + done.stderr  # Fast DDS logs its parser's errors on stdout
    assert done.returncode == 0 and "created" in done.stdout, output
    assert "XMLPARSER" not in output and "Error" not in output, output
