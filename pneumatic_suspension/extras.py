"""What a missing optional dependency means to a user: the extra to install, in one line.

``pip install pneumatic_suspension`` installs the physics and the offline
commands; the figures, the ROS 2 nodes and Dask sweeps need extras
(``setup.py``). A command or node that needs one says which, instead of a
traceback.
"""
from typing import Optional

#: Top-level module -> the extra that brings it.
EXTRA_OF_MODULE = {
    'matplotlib': 'plots',
    'dask': 'dask', 'distributed': 'dask',
    'rclpy': 'ros', 'rcl_interfaces': 'ros', 'rosidl_runtime_py': 'ros',
    'builtin_interfaces': 'ros', 'std_msgs': 'ros', 'sensor_msgs': 'ros',
    'geometry_msgs': 'ros', 'std_srvs': 'ros', 'diagnostic_msgs': 'ros',
    'ament_index_python': 'ros',
}


def missing_extra(error: ModuleNotFoundError) -> Optional[str]:
    """The sentence for a module an extra brings, or None (a module no extra brings: a bug,
    or a broken install, whose traceback is the useful report).

    >>> missing_extra(ModuleNotFoundError("No module named 'matplotlib'", name='matplotlib'))
    "needs matplotlib, which the extra 'plots' installs: pip install 'pneumatic_suspension[plots]'"
    """
    module = (error.name or '').split('.')[0]
    extra = EXTRA_OF_MODULE.get(module)
    if extra is None:
        return None
    return (f'needs {module}, which the extra {extra!r} installs: '
            f"pip install 'pneumatic_suspension[{extra}]'")
