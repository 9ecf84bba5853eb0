"""The ROS 2 nodes: thin shells over :mod:`pneumatic_suspension.realtime.model` and the physics.

Each node is one class and a ``main`` (the console script ``ros2 run`` finds,
also ``python -m pneumatic_suspension.nodes.<name>``); endpoints come from the
interface contract (:mod:`pneumatic_suspension.interfaces`).
"""
