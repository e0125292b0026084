"""The whole controller parameter set, checked at once: one function for every
configuration of the control loop (start-up and each change,
:func:`tdc_control.loop.config.build_config`) and for the offline tools.

A change is checked against every parameter's rule (:class:`~tdc_control.params.ParamSpec`)
and against every law's own cross-field rules, whichever law is active: a value stored
unchecked while another law runs (``b_hat: [nan]`` under ``tdcim``) would make a later,
valid ``law: filtered_tdc`` fail, or worse, be used. No ROS import.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from tdc_control.laws import LAW_SPEC, LAWS, law_specs
from tdc_control.loop.node_specs import CONTROLLER_NODE_SPECS
from tdc_control.params import Params, ParamSpec, check_names, check_specs
from tdc_control.reference.blend import BLEND_SPECS
from tdc_control.reference.generators import REFERENCE_SPECS, Reference


def controller_specs() -> tuple[ParamSpec, ...]:
    """Every parameter of the controller: laws, reference and the node's own, once each."""
    specs: dict[str, ParamSpec] = {}
    for spec in CONTROLLER_NODE_SPECS + law_specs() + REFERENCE_SPECS + BLEND_SPECS:
        specs.setdefault(spec.name, spec)
    return tuple(specs.values())


def validate_params(params: Mapping[str, Any], n_joints: int,
                    specs: Iterable[ParamSpec] | None = None, *,
                    build_active_law: bool = True) -> Params:
    """Check a complete controller parameter set; return it checked (ints as floats for
    doubles, arrays as lists), defaults filled in for names it lacks.

    Raises :class:`ConfigError` (one line: the field, the value, the rule) if a name is
    unknown, any value breaks its spec's rule (length per joint included) — the parameters
    of the laws not in use too — or the active law cannot be built from the set (its
    cross-field rules: ``ipid.k`` without ``ipid.t_d``, LQR weights without a stabilising
    solution; another law's are checked when a switch to it is proposed).

    >>> validate_params({'law': 'tdcim', 'b_hat': [float('nan')]}, 1)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    tdc_control.params.ConfigError: b_hat: [nan] must be finite (rule: each value > 0 ...)
    """
    specs = tuple(controller_specs() if specs is None else specs)
    check_names(params, {spec.name for spec in specs}, 'controller')
    merged: Params = {spec.name: spec.default for spec in specs}
    merged.update(params)
    checked = check_specs(merged, specs, n_joints)
    # Every value is checked by its rule above, whichever law reads it; the active law is
    # also built (its cross-field rules: iPID's three gains together, a stabilising LQR).
    # Another law's cross-field rules are checked when it is chosen: a switch that breaks
    # them is refused then, and SetParameters, which sets one name at a time, can still
    # change ipid.k, ipid.t_d, ipid.t_i in turn while another law runs.
    # ``build_active_law=False``: the caller builds it next (the controller node's
    # build_config); an LQR design for 6 joints costs a quarter of a second, once is enough.
    law = LAWS[LAW_SPEC.check(checked.get(LAW_SPEC.name, LAW_SPEC.default))]
    if build_active_law:
        law.from_params(checked, n_joints)
    Reference.from_params(checked, n_joints)
    return checked
