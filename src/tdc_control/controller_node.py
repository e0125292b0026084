"""``python -m tdc_control.controller_node``: the node lives in
:mod:`tdc_control.ros.controller_node`; this name stays for ``ros2 run`` entry points and
scripts that use it."""

from __future__ import annotations

import sys

from tdc_control.ros.controller_node import (
    COMMAND_TYPES,
    NODE_NAME,
    NODE_SPECS,
    ControllerNode,
    main,
)

__all__ = ['COMMAND_TYPES', 'NODE_NAME', 'NODE_SPECS', 'ControllerNode', 'main']

if __name__ == '__main__':
    sys.exit(main())
