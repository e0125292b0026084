"""The package's optional dependencies: what each one is for and how to get it.

The core (laws, loop, nodes, bags) runs without them; a feature that needs one imports it
through :func:`require`, which says in one line what is missing and how to install it
(a :class:`~tdc_control.params.UserError`: the CLI prints it, exit code 2).
"""

from __future__ import annotations

import importlib
import importlib.util
from dataclasses import dataclass
from types import ModuleType

from tdc_control.params import UserError


@dataclass(frozen=True)
class OptionalDependency:
    """An optional module: the feature that needs it and how to install it."""

    module: str
    feature: str
    install: str


MUJOCO = OptionalDependency('mujoco', 'the mujoco plant model',
                  "pip install 'tdc_control[mujoco]' (or mujoco)")
NUMBA = OptionalDependency('numba', "the 1-DOF arm's compiled sub-step loop",
                 "pip install 'tdc_control[fast]' (or numba)")
FOXGLOVE = OptionalDependency('foxglove', 'the live view (tdc view)',
                    "pip install 'tdc_control[view]' (or foxglove-sdk)")
# the ROS 2 pieces with no PyPI wheel: a ROS install has them, the pip path builds them from
# ../shared/vendor (tools/build_vendor.sh)
LAUNCH = OptionalDependency('launch_ros', 'the launch files (ros2 launch tdc_control ...)',
                  'apt install ros-jazzy-launch-ros, or `make` with ../shared/vendor')
CONTROL_MSGS = OptionalDependency('control_msgs', 'the control_msgs interfaces',
                        'apt install ros-jazzy-control-msgs, or `make` with ../shared/vendor')
ALL = (MUJOCO, NUMBA, FOXGLOVE, LAUNCH, CONTROL_MSGS)


class MissingDependency(UserError, ImportError):
    """An optional module a requested feature needs is not installed."""


def message(dependency: OptionalDependency) -> str:
    """The one line saying what is missing, for what, and how to get it."""
    return (f'{dependency.feature} needs the {dependency.module} package, not installed: '
            f'{dependency.install}')


def available(dependency: OptionalDependency) -> bool:
    """Whether ``dependency`` can be imported (without importing it)."""
    try:
        return importlib.util.find_spec(dependency.module) is not None
    except (ImportError, ValueError):
        return False


def require(dependency: OptionalDependency) -> ModuleType:
    """The imported module, or :class:`MissingDependency` with :func:`message`."""
    try:
        return importlib.import_module(dependency.module)
    except ImportError as exc:
        if exc.name is not None and exc.name.split('.')[0] != dependency.module.split('.')[0]:
            raise        # the module is there but broken: its own error, not "missing"
        raise MissingDependency(message(dependency)) from None
