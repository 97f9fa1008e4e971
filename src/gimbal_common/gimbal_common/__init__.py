"""gimbal_common: the graph's contract, shared by every node package and by gimbal_ws.

Top-level modules are plain Python (no rclpy): the parameter-declaration system, the step time
base. ``gimbal_common.ros`` holds what the nodes share with ROS (runtime, parameters bridge,
topics, wire format, QoS, lockstep join, input hygiene, diagnostics).
"""
