"""The ROS 2 pieces without PyPI wheels (launch, launch_ros, control_msgs): a test that needs
them calls :func:`require` first.

On a machine without them (a pip install without ``../shared/vendor``) such a test skips
saying what is missing and how to get it; with ``CI=true`` it fails instead: CI has the
vendor sources, so a skip there would hide a broken build (``make`` runs
tools/build_vendor.sh).
"""

from __future__ import annotations

import importlib.util
import os

import pytest

HOW = ('a ROS 2 Jazzy install has them; on the pip path `make` builds them from '
       '../shared/vendor (tools/build_vendor.sh)')


def missing(*modules: str) -> list[str]:
    """Those of ``modules`` that cannot be imported."""
    gone = []
    for module in modules:
        try:
            if importlib.util.find_spec(module) is None:
                gone.append(module)
        except ImportError:
            gone.append(module)
    return gone


def require(*modules: str) -> None:
    """Skip (fail under CI=true) unless every one of ``modules`` imports; at module level too."""
    gone = missing(*modules)
    if not gone:
        return
    reason = f'needs {", ".join(gone)}, not installed: {HOW}'
    if os.environ.get('CI', '').lower() == 'true':
        pytest.fail(f'CI: {reason}', pytrace=False)
    pytest.skip(reason, allow_module_level=True)
