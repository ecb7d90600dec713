"""rehab_bag: session bags (rosbag2 MCAP/SQLite): writer, streaming reader, typestore, recorder and player nodes."""
