"""The ROS runtime every colcos process shares: ``rclpy.init`` with the project's Fast DDS
profile, the lean executor, parameters declared from settings records, rclpy QoS profiles
of the contract, and the discovery server. The only colcos package besides the nodes and
drivers that imports rclpy."""
