"""Plant models that stand in for the hardware: pure Python/numpy, no ROS import.

``PLANTS`` maps the ``model`` parameter to its class; :func:`build_plant` builds one from flat
params-file parameters. They load on first use (PEP 562), so that importing a light module of
the package (its node specs) does not import every model.
"""

from __future__ import annotations

from typing import Any

__all__ = ['PLANTS', 'build_plant', 'plant_specs']


def __getattr__(name: str) -> Any:
    if name in __all__:
        from tdc_plant_sim import registry
        return getattr(registry, name)
    raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
