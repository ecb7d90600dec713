"""rosbag2's metadata.yaml (version 9, Jazzy) and the QoS text MCAP channels carry.

One place for the format, used by :class:`~rehab_bag.writer.SessionBagWriter`
when it closes a bag and by :func:`~rehab_bag.recover.recover_bag` when it
rebuilds one. The layout is what ``ros2 bag record -s mcap`` and rosbags'
writer produce, so ``ros2 bag info``, rosbags and the project's reader take
it as theirs.
"""
from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from io import StringIO
from pathlib import Path
from typing import Any

from rosbags.interfaces import Qos
from rosbags.rosbag2.metadata import dump_qos_v9
from ruamel.yaml import YAML

__all__ = ["BAG_VERSION", "METADATA_FILE", "TopicEntry", "bag_metadata", "dump_yaml", "qos_yaml",
           "write_metadata"]

#: rosbag2 metadata version written (Jazzy's).
BAG_VERSION = 9
METADATA_FILE = "metadata.yaml"


def dump_yaml(data: Any) -> str:
    """YAML as rosbag2/rosbags write it (block style)."""
    yaml = YAML(typ="safe")
    yaml.default_flow_style = False
    out = StringIO()
    yaml.dump(data, out)
    return out.getvalue()


def qos_yaml(qos: Sequence[Qos]) -> str:
    """``offered_qos_profiles`` as an MCAP channel's metadata holds it."""
    return dump_yaml(dump_qos_v9(list(qos))).strip()


@dataclass
class TopicEntry:
    """One connection of a bag as metadata.yaml lists it."""

    topic: str
    msgtype: str
    count: int
    qos: list[Qos] = field(default_factory=list)
    serialization_format: str = "cdr"
    #: RIHS01 type hash ('' when the type is not known)
    digest: str = ""


def bag_metadata(file_name: str, topics: Sequence[TopicEntry], start_ns: int, end_ns: int) -> dict[str, Any]:
    """The ``rosbag2_bagfile_information`` mapping of a one-file MCAP bag.

    Args:
        file_name: the storage file, relative to the bag directory.
        topics: every connection, with its message count.
        start_ns, end_ns: first and last log time [ns] (ignored when empty).
    """
    count = sum(t.count for t in topics)
    start = int(start_ns) if count else 0
    duration = max(0, int(end_ns) - start) if count else 0
    return {
        "version": BAG_VERSION,
        "storage_identifier": "mcap",
        "relative_file_paths": [file_name],
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": count,
        "topics_with_message_count": [
            {
                "topic_metadata": {
                    "name": t.topic,
                    "type": t.msgtype,
                    "serialization_format": t.serialization_format,
                    "offered_qos_profiles": dump_qos_v9(list(t.qos)),
                    "type_description_hash": t.digest,
                },
                "message_count": t.count,
            }
            for t in topics
        ],
        "compression_format": "",
        "compression_mode": "",
        "files": [{"path": file_name, "starting_time": {"nanoseconds_since_epoch": start},
                   "duration": {"nanoseconds": duration}, "message_count": count}],
        "custom_data": None,
        "ros_distro": os.environ.get("ROS_DISTRO", "jazzy"),
    }


def write_metadata(bag_dir: Path, info: dict[str, Any]) -> Path:
    """Write ``bag_dir/metadata.yaml`` atomically (a temporary file, then rename)."""
    path = Path(bag_dir) / METADATA_FILE
    tmp = path.with_suffix(".yaml.tmp")
    tmp.write_text(dump_yaml({"rosbag2_bagfile_information": info}), encoding="utf-8")
    tmp.replace(path)
    return path
