"""Analysis of the laws and loops, pure (numpy, scipy, python-control; no ROS).

:mod:`~tdc_control.analysis.stability` the SISO bounds on a pure inertia (papers 000 and 001);
:mod:`~tdc_control.analysis.linear_plant`, :mod:`~tdc_control.analysis.law_models` and
:mod:`~tdc_control.analysis.closed_loop` the linearised n-joint loop with latency;
:mod:`~tdc_control.analysis.windows` its stability windows and costs;
:mod:`~tdc_control.analysis.pose` and :mod:`~tdc_control.analysis.region` poses and regions;
:mod:`~tdc_control.analysis.tune` the choice of M̄; :mod:`~tdc_control.analysis.plots` plots.
"""
