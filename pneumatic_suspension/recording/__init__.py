"""Recording: rosbag2-compatible MCAP bags, knowing nothing of ROS nodes or of the physics.

* :mod:`.definitions` -- message definition texts (rosbag2's concatenated
  ``.msg`` form) and type hashes, from the ``share/`` directory of the
  message packages.
* :mod:`.writer` -- :class:`BagWriter`, the bag directory: MCAP files in
  rosbag2's layout, split by size or duration, and ``metadata.yaml``.
* :mod:`.reader` -- reading bags back (decoded with ``mcap_ros2``).
"""
from .errors import BagError, DefinitionNotFoundError

__all__ = ['BagError', 'DefinitionNotFoundError']
