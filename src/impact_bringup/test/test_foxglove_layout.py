"""The shipped Foxglove layout (config/foxglove_layout.json) draws only what the recording holds."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from impact_bringup.graph.recorded import RECORDED_TOPICS
from impact_bringup.job.scene_recording import SCENE_TOPICS
from tf2_msgs.msg import TFMessage

LAYOUT = Path(__file__).resolve().parents[3] / "config" / "foxglove_layout.json"
CLASSES = {topic: cls for topic, (_name, cls) in RECORDED_TOPICS.items()}
CLASSES.update(
    {
        "/robot_description": String,
        "/tf": TFMessage,
        "/tf_static": TFMessage,
        "/impact_sim/markers": MarkerArray,
    }
)
PATH = re.compile(r"^(/[\w/]+)((?:\.\w+(?:\[\d+\])?)*)$")


def _layout() -> dict:
    return json.loads(LAYOUT.read_text())


def _panels(tree) -> list[str]:
    if isinstance(tree, str):
        return [tree]
    return _panels(tree["first"]) + _panels(tree["second"])


def _paths(layout: dict) -> list[str]:
    found = []
    for config in layout["configById"].values():
        found += [p["value"] for p in config.get("paths", [])]
        found += [config["topicPath"]] if "topicPath" in config else []
        found += list(config.get("topics", {}))
    return found


def test_every_panel_is_placed_and_configured():
    layout = _layout()
    assert sorted(_panels(layout["layout"])) == sorted(layout["configById"])
    kinds = {name.split("!")[0] for name in layout["configById"]}
    assert {"3D", "Plot", "StateTransitions"} <= kinds
    scene = layout["configById"]["3D!impact_scene"]
    assert scene["topics"]["/impact_sim/markers"]["visible"] and scene["followTf"] == "world"
    # the URDF drawn from /tf (every robot's root is world), the camera following it
    assert scene["topics"]["/robot_description"]["visible"]
    assert scene["followMode"] == "follow-pose"


@pytest.mark.parametrize("path", _paths(_layout()))
def test_message_paths_name_recorded_topics_and_real_fields(path):
    assert set(CLASSES) == set(RECORDED_TOPICS) | set(SCENE_TOPICS)
    match = PATH.match(path)
    assert match, path
    topic, fields = match.groups()
    assert topic in CLASSES, f"{topic} is not recorded"
    value = CLASSES[topic]()
    for part in filter(None, fields.split(".")):
        name, _, index = part.partition("[")
        assert name in value.get_fields_and_field_types(), (path, name)
        value = getattr(value, name)
        if index:
            assert hasattr(value, "__len__"), f"{path}: {name} is not an array"
            break  # an array element: a number of the array's type
