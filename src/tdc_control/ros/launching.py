"""What the package's launch files (``launch/*.launch.py``) share: the nodes' executables and
the package's default parameter files, found on both install paths.

On a ROS install (colcon, or the distribution) the nodes are executables of the package
(``lib/tdc_control/<name>``, found by ``launch_ros`` through the ament index) and the
parameter files are in its share directory; on the pip path (a venv) the package is not in
the ament index: the console scripts next to the venv's python, the repository's config/.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ament_index_python.packages import PackageNotFoundError, get_package_prefix

from tdc_control import interface
from tdc_control.ros.processes import executable

PACKAGE = 'tdc_control'


def node_executable(name: str) -> dict[str, Any]:
    """``launch_ros.actions.Node`` keyword arguments that start the console script ``name``."""
    try:
        prefix = Path(get_package_prefix(PACKAGE))
    except (PackageNotFoundError, OSError):     # OSError: no AMENT_PREFIX_PATH (a venv)
        prefix = None
    if prefix is not None and (prefix / 'lib' / PACKAGE / name).exists():
        return {'package': PACKAGE, 'executable': name}
    return {'executable': executable(name)}


def config_file(launch_file: str, name: str) -> str:
    """The package's parameter file ``config/<name>`` beside the launch directory of
    ``launch_file`` (share/tdc_control/{launch,config} installed; launch/, config/ in the
    source tree)."""
    return str(Path(launch_file).resolve().parent.parent / 'config' / name)


# what a loop's bag holds (the topics of ``tdc demo``'s bag), relative names: in the namespace
RECORDED = (interface.JOINT_STATES, interface.EFFORT_COMMANDS,
            f'{interface.CONTROLLER_NODE}/controller_state',
            f'{interface.PLANT_NODE}/applied_commands', interface.CLOCK, interface.DIAGNOSTICS,
            f'{interface.CONTROLLER_NODE}/law_state')


def recorded_topics(namespace: str = '') -> list[str]:
    """:data:`RECORDED` as the graph names them with the recorder in ``namespace``."""
    prefix = f'/{namespace.strip("/")}' if namespace.strip('/') else ''
    return [topic if topic.startswith('/') else f'{prefix}/{topic}' for topic in RECORDED]


def recorder_command(bag_dir: str, namespace: str = '') -> list[str]:
    """``tdc bag record`` of :data:`RECORDED` to the new directory ``bag_dir``, its relative
    topic names resolved in ``namespace``."""
    command = [executable('tdc'), 'bag', 'record', '-o', bag_dir, *RECORDED]
    if namespace.strip('/'):
        command += ['--ros-args', '-r', f'__ns:=/{namespace.strip("/")}']
    return command
