"""Campaigns: many runs of one experiment over seeds and varied parameters, in parallel on Dask.

    spec = load_campaign('sse_bias')          # a shipped name or a YAML path (spec.py)
    runs = expand(spec)                       # one RunSpec per (parameter point, seed)
    result = run_campaign(spec, 'out/sse_bias', jobs=2)
    result.rows, result.failures              # also out/sse_bias/results.csv

The modules: :mod:`.spec` (the campaign file and its expansion), :mod:`.engine` (Dask, resume,
the results table), :mod:`.archive` (one run, archived in ``runs/<i>/``), :mod:`.run_one` (the
child process of a graph run), :mod:`.experiments` (the ``runner: core`` points), :mod:`.figures`
(mean over seeds with confidence bands) and :mod:`.cli` (``spacecraft campaign``).
"""
from spacecraft_nodes.campaign.engine import CampaignResult, run_campaign
from spacecraft_nodes.campaign.spec import (CampaignError, CampaignSpec, RunSpec, expand, load_campaign,
                                            shipped_campaigns)

__all__ = ['CampaignError', 'CampaignSpec', 'RunSpec', 'CampaignResult', 'load_campaign', 'expand',
           'run_campaign', 'shipped_campaigns']
