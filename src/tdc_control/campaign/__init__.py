"""Campaigns (``tdc campaign``): thousands of ``tdc sim`` runs over what is uncertain, on a
local process pool or a Dask distributed cluster, with the results as a parquet table, a
summary and a picture.

- :mod:`~tdc_control.campaign.spec`: the YAML spec, checked before any run starts;
- :mod:`~tdc_control.campaign.runs`: the grid × seeded samples as resolved runs (run ids);
- :mod:`~tdc_control.campaign.execute`: one run, exactly ``tdc sim``'s, as a row;
- :mod:`~tdc_control.campaign.engines`: in-process, local pool, Dask;
- :mod:`~tdc_control.campaign.results`: the table, written as runs finish, resumable;
- :mod:`~tdc_control.campaign.runner`: spec → table with a progress bar;
- :mod:`~tdc_control.campaign.summary`, :mod:`~tdc_control.campaign.plot`: words, picture.
"""

from tdc_control.campaign.errors import ResultsError, SpecError
from tdc_control.campaign.runs import Run, expand
from tdc_control.campaign.spec import CampaignSpec, load_spec, parse_spec

__all__ = ['CampaignSpec', 'ResultsError', 'Run', 'SpecError', 'expand', 'load_spec',
           'parse_spec']
