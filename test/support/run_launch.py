"""Run a launch file as ``ros2 launch FILE name:=value ...`` does (ros2launch's
``launch_a_launch_file``): a ``launch.LaunchService`` given the command line, the file
included through ``AnyLaunchDescriptionSource`` with the ``name:=value`` arguments; its exit
code is the service's. Run as a script (the tests' launch process):

    python test/support/run_launch.py launch/tdc_loop.launch.py mode:=lockstep
"""

from __future__ import annotations

import faulthandler
import signal
import sys
from collections.abc import Sequence

from launch import LaunchDescription, LaunchService
from launch.actions import IncludeLaunchDescription
from launch.launch_description_sources import AnyLaunchDescriptionSource


def run(path: str, arguments: Sequence[str]) -> int:
    pairs = []
    for argument in arguments:
        name, sep, value = argument.partition(':=')
        if not sep:
            raise SystemExit(f'{argument!r}: launch arguments are name:=value')
        pairs.append((name, value))
    # noninteractive: as `ros2 launch --noninteractive` (no terminal here)
    service = LaunchService(argv=list(arguments), noninteractive=True)
    service.include_launch_description(LaunchDescription([
        IncludeLaunchDescription(AnyLaunchDescriptionSource(path), launch_arguments=pairs)]))
    return service.run()


if __name__ == '__main__':
    faulthandler.register(signal.SIGUSR1)      # a stuck launch: its threads' stacks
    sys.exit(run(sys.argv[1], sys.argv[2:]))
