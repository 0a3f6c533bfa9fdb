"""Live runs: the pipeline against a robot over a network transport, and the simulator as a robot process.

``transport`` (publish / subscribe / request over Zenoh, topics laid out as zenoh-bridge-ros2dds lays
out ROS 2 topics, CDR payloads), ``codec`` (CDR through the rosbags typestore the ingest uses),
``robot`` (the simulator in its own process: sensors out, ``/cmd_vel`` in, the arm as a request),
``frames`` (the newest synchronized frame from the latest messages), ``safety`` (limits, deadman,
staleness, e-stop), ``node`` (the pipeline process: the one ``Pipeline`` object and the executive),
``outputs`` (status JSON, the map as a MarkerArray), ``recorder`` (``--record`` MCAP), ``demo`` and
``check`` (a recording stepped again, offline, against the live run).
See docs/live.md.
"""
