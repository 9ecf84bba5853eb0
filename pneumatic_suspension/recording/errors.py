"""Named errors of the recording side, each saying what to do."""


class BagError(RuntimeError):
    """A bag cannot be written or read as asked (closed, missing, not a rosbag2 MCAP)."""


class DefinitionNotFoundError(LookupError):
    """No ``.msg`` file for a message type: its package's ``share/`` directory is not found."""
