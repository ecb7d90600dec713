"""rehab_bag: session bags (rosbag2 MCAP/SQLite).

writer (bounded chunks: a killed recorder loses at most 0.1 s), metadata
(metadata.yaml), reader (BagStream, the one streaming reader; load_session),
source and mcap_scan (closed bags via rosbags, bags never closed via a raw
scan), recover (``rehab bag recover``), typestore, playback, and the recorder
and player nodes. See docs/bags.md.
"""
