"""colcos-bag: record, play, inspect and recover rosbag2 bags (metadata.yaml + MCAP).

The format logic (message definitions, QoS records, writing, reading, recovery) lives in
plain modules without rclpy; ``recorder`` and ``player`` are the ROS adapters and ``cli``
the command line. For reading a bag from Python, see :mod:`colcos_bag.reader`:

    from colcos_bag.reader import read_messages
    for topic, msgtype, stamp_ns, msg in read_messages("runs/x/bag"):
        ...
"""
