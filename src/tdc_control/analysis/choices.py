"""The names the analysis accepts that the CLI's parsers offer as choices (``tdc analyze``,
``tdc tune``). Plain tuples, no numpy: a parser reads them without loading the analysis."""

from __future__ import annotations

# the laws whose loop on a pure inertia the paper-000 analysis models
# (:mod:`tdc_control.analysis.stability`)
INERTIA_LAWS = ('tdc', 'tdcim', 'ipid')

# τ(k−1) of the estimate, ``--effort``: the laws' tde_effort choices
# (:data:`tdc_control.laws.tde_effort.TDE_EFFORTS`) and reported, the old name of measured
EFFORT_CHOICES = ('reported', 'commanded', 'measured', 'aligned')

# what ``tdc analyze --sweep NAME=…`` can vary: a field of paper 001's filtered-TDC loop
# (:class:`tdc_control.analysis.stability.FilteredTdcLoop`) or a figure of paper 000's loop on
# a pure inertia
LOOP_SWEEPS = ('b_hat', 'omega_c', 'omega_r', 'zeta_r', 'k_p', 'k_d', 'b')
INERTIA_SWEEPS = ('m_bar', 'k_d', 'k_p', 'inertia')
