# The recorder's settings; a run adds its own file with bag_path.
recorder:
  ros__parameters:
    # 1 MiB uncompressed, rosbag2's mcap default; at the graph's ~1 MB/s about one chunk a second.
    chunk_size_bytes: 1048576
    # Worst-case loss on SIGKILL or power cut: the messages of the last 0.5 s (README, "Recording").
    flush_interval_s: 0.5
    compression: zstd
    # Late joiners are picked up within 0.2 s; their first messages before that are not seen.
    discovery_period_s: 0.2
    # 10 s of a 1 kHz stream, as deep as the writers' history (dcsteer_common/qos.py): a busy
    # machine can stall the recorder that long without loss.
    queue_depth: 10000
    # false: the EventsExecutor, ~15 us a message, publish time = receipt, no loss count from
    # sequence numbers; true: ~95 us a message (drops beyond ~5k messages/s on this machine).
    publisher_info: false
    # Assumption: 64 MiB, about a minute of the graph at its full real-time rate uncompressed
    # (about 1 MB/s): the bag is closed with its index while there is still room for it.
    min_free_bytes: 67108864
    include_regex: ".*"
    exclude_regex: ""
