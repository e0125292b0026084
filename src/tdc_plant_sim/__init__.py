"""Plant models that stand in for the hardware: pure Python/numpy, no ROS import.

``PLANTS`` maps the ``model`` parameter to its class; :func:`build_plant` builds one from flat
params-file parameters.
"""

from tdc_plant_sim.registry import PLANTS, build_plant, plant_specs

__all__ = ['PLANTS', 'build_plant', 'plant_specs']
