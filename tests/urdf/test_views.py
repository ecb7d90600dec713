"""The Foxglove layout and the RViz config in docs/ name what a session bag
holds: every topic is one the recorder records, every plotted field exists
in that topic's message type (an index into an array field counts)."""
from __future__ import annotations

import json
import re
from pathlib import Path

import yaml

from rehab_bag.typestore import rehab_typestore
from rehab_contracts.topics import LATCHED, SESSION_TOPICS, WRENCH_PREFIX

ROOT = Path(__file__).resolve().parents[2]


def _field_type(msgtype: str, path: list[str]) -> str:
    """The type at `path` in `msgtype` (AssertionError naming a field that does not exist)."""
    store = rehab_typestore()
    current = msgtype
    for name in path:
        name = re.sub(r"\[\d+\]$", "", name)
        fields = dict((f[0], f[1]) for f in store.fielddefs[current][1])
        assert name in fields, f"{current} has no field {name!r} (fields: {sorted(fields)})"
        kind = fields[name]
        # (Nodetype, detail): a nested message names its type; sequences and arrays wrap it
        detail = kind[1]
        while isinstance(detail, tuple) and len(detail) == 2 and isinstance(detail[0], tuple):
            detail = detail[0][1]
        current = detail if isinstance(detail, str) and "/" in detail else "primitive"
    return current


def test_the_field_check_finds_a_field_that_is_not_there():
    assert _field_type("geometry_msgs/msg/WrenchStamped", ["wrench", "force", "x"]) == "primitive"
    try:
        _field_type("sensor_msgs/msg/JointState", ["positions[0]"])
    except AssertionError as exc:
        assert "no field 'positions'" in str(exc)
    else:
        raise AssertionError("a misspelt field passed")


def test_the_foxglove_layout_plots_fields_the_session_records():
    layout = json.loads((ROOT / "docs" / "foxglove" / "session_layout.json").read_text())
    panels = layout["configById"]
    assert any(k.startswith("3D!") for k in panels) and sum(k.startswith("Plot!") for k in panels) >= 3
    paths = [p["value"] for k, c in panels.items() if k.startswith("Plot!") for p in c["paths"]]
    assert any(".position[" in p for p in paths) and any(".effort[" in p for p in paths)
    assert any(".wrench.force." in p for p in paths)
    for value in paths:
        topic, _, rest = value.partition(".")
        assert topic in SESSION_TOPICS, value
        _field_type(SESSION_TOPICS[topic], rest.split("."))
    three_d = next(c for k, c in panels.items() if k.startswith("3D!"))
    assert all(t in SESSION_TOPICS or t.startswith(WRENCH_PREFIX) for t in three_d["topics"])
    assert "/robot_description" in three_d["topics"]
    # the layout's mosaic names only panels it configures
    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])
    assert set(leaves(layout["layout"])) == set(panels)


def test_the_rviz_config_shows_the_robot_its_tf_and_the_force():
    cfg = yaml.safe_load((ROOT / "docs" / "rviz" / "session.rviz").read_text())
    displays = {d["Class"]: d for d in cfg["Visualization Manager"]["Displays"]}
    robot = displays["rviz_default_plugins/RobotModel"]
    assert robot["Description Topic"]["Value"] == "/robot_description" in LATCHED
    assert robot["Description Topic"]["Durability Policy"] == "Transient Local"
    assert "rviz_default_plugins/TF" in displays
    wrench = displays["rviz_default_plugins/Wrench"]["Topic"]["Value"]
    assert SESSION_TOPICS[wrench] == "geometry_msgs/msg/WrenchStamped"
    assert {"/tf", "/tf_static"} <= set(SESSION_TOPICS)
