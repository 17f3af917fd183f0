"""The shipped Foxglove layouts open panels on topics a run really serves."""
from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from spacecraft_nodes.graph.contract import load_contract
from spacecraft_nodes.live.bridge import EVENTS_TOPIC

LAYOUTS = sorted((Path(__file__).resolve().parents[2] / 'docs' / 'foxglove').glob('*.json'))


def _leaves(node):
    if isinstance(node, str):
        return [node]
    return _leaves(node['first']) + _leaves(node['second'])


def test_one_layout_per_layer():
    assert [p.stem for p in LAYOUTS] == ['encoding', 'fault_diagnosis', 'secure_estimation']


@pytest.mark.parametrize('path', LAYOUTS, ids=lambda p: p.stem)
def test_layout_panels_are_placed_and_read_served_topics(path):
    doc = json.loads(path.read_text())
    assert sorted(_leaves(doc['layout'])) == sorted(doc['configById'])
    served = {t.name: t for t in load_contract().recorded()}
    kinds = [panel_id.split('!')[0] for panel_id in doc['configById']]
    assert kinds.count('DiagnosticSummary') == 1      # every layout shows the run's /diagnostics
    for panel_id, config in doc['configById'].items():
        kind = panel_id.split('!')[0]
        if kind == 'RosOut':
            assert config['topicToRender'] == EVENTS_TOPIC
            continue
        if kind == 'DiagnosticSummary':
            topic = served[config['topicToRender']]     # recorded, so the bridge serves it
            assert topic.type == 'diagnostic_msgs/msg/DiagnosticArray'
            assert {'minLevel', 'pinnedIds', 'hardwareIdFilter', 'sortByLevel'} <= set(config)
            continue
        for entry in config['paths']:
            m = re.fullmatch(r'(/[a-z_/]+)\.position\[(\d+)\]', entry['value'])
            assert m, entry['value']
            assert m.group(1) in served, f'{panel_id}: {m.group(1)} is not a recorded topic'
            assert served[m.group(1)].type == 'sensor_msgs/msg/JointState'
