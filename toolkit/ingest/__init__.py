"""Ingest: ROS1 bags, ROS 2 bags and MCAP files of one run into a dataset (``ingest(paths, out, options)``)."""
