"""ROS 2 adapter support shared by every node of the graph (topics, QoS, messages, lockstep joins).

Only this subpackage and the packages' ``*_node`` modules import ROS; the model core never does.
"""
