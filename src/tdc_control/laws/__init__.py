"""The control laws: pure numpy, n joints, no ROS import.

``LAWS`` maps the ``law`` parameter to its class; :func:`build_law` builds one from flat
params-file parameters.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from tdc_control.laws.base import Law, LawHistory, LawInternals
from tdc_control.laws.filtered_tdc import FilteredTdc
from tdc_control.laws.gains import ipid_gains_from_tdcim, tdcim_gains_from_ipid
from tdc_control.laws.ipid import IPid
from tdc_control.laws.lqr_integral import LqrIntegral
from tdc_control.laws.tdc import Tdc
from tdc_control.laws.tdcim import Tdcim
from tdc_control.params import ParamSpec

LAWS: dict[str, type[Law]] = {
    Tdcim.name: Tdcim,
    IPid.name: IPid,
    Tdc.name: Tdc,
    FilteredTdc.name: FilteredTdc,
    LqrIntegral.name: LqrIntegral,
}

LAW_SPEC = ParamSpec('law', 'tdcim', 'string',
                     'Control law: ' + ', '.join(LAWS) + '. Swappable at run time (bumpless).',
                     choices=tuple(LAWS))


def law_specs() -> tuple[ParamSpec, ...]:
    """Every law parameter once (the union over the laws, first description wins)."""
    seen: dict[str, ParamSpec] = {LAW_SPEC.name: LAW_SPEC}
    for law in LAWS.values():
        for spec in law.specs():
            seen.setdefault(spec.name, spec)
    return tuple(seen.values())


def build_law(params: Mapping[str, Any], n_joints: int) -> Law:
    """Build the law named by ``params['law']`` from flat parameters (defaults filled in)."""
    name = LAW_SPEC.check(params.get('law', LAW_SPEC.default))
    return LAWS[name].from_params(params, n_joints)


__all__ = ['LAWS', 'LAW_SPEC', 'FilteredTdc', 'IPid', 'Law', 'LawHistory', 'LawInternals',
           'LqrIntegral', 'Tdc', 'Tdcim',
           'build_law', 'ipid_gains_from_tdcim', 'law_specs', 'tdcim_gains_from_ipid']
