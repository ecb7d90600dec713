"""Read a recorded session (any rosbag2 bag, MCAP or SQLite): the package's reading API in one place.

The reading code is split by concern; import from here or from the module itself:

- :mod:`rehab_bag.stream`: :class:`BagStream`, the one way to read a bag
  (raw, deserialised, or numpy columns in chunks), and :class:`TopicInfo`;
- :mod:`rehab_bag.topic_chunk`: :class:`TopicSpec` (what to decode of a
  topic) and :class:`TopicChunk` (what came out);
- :mod:`rehab_bag.time_check`: :class:`TimeCheck` (header stamp or log time);
- :mod:`rehab_bag.cdr_columns`: the vectorised CDR decoder behind the chunks;
- :mod:`rehab_bag.session`: :func:`load_session`, the loop streams of a
  session as whole arrays (:class:`Session`);
- :mod:`rehab_bag.source`: opening the storage, :class:`BagReadError`,
  :class:`UnclosedBag` and :func:`reading_unclosed_bags`.
"""
from __future__ import annotations

from rehab_bag.cdr_columns import make_layout
from rehab_bag.session import SESSION_TOPICS, Session, load_session
from rehab_bag.source import BagReadError, UnclosedBag, reading_unclosed_bags
from rehab_bag.stream import BagStream, TopicInfo
from rehab_bag.time_check import TimeCheck
from rehab_bag.topic_chunk import TopicChunk, TopicSpec

__all__ = [
    "SESSION_TOPICS",
    "BagReadError",
    "BagStream",
    "Session",
    "TimeCheck",
    "TopicChunk",
    "TopicInfo",
    "TopicSpec",
    "UnclosedBag",
    "load_session",
    "make_layout",
    "reading_unclosed_bags",
]
