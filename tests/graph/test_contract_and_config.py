import importlib

import yaml
from importlib import resources

from spacecraft_nodes.graph.contract import load_contract


def test_contract_types_import_and_roles_are_known():
    c = load_contract()
    for t in c.topics.values():
        assert t.msg_class() is not None
        assert t.publishers, f'{t.name} has no publisher'
        assert t.fields, f'{t.name} documents no fields'
    assert {'plant', 'network', 'controller'} <= set(c.graph_roles())
    for t in c.recorded():
        assert 'recorder' in t.barrier_subscribers


def test_shipped_parameter_files_match_the_nodes_declared_defaults():
    contract = load_contract()
    for role in contract.graph_roles(lambda path: True):
        module = contract.roles[role].module
        declared = importlib.import_module(module).PARAMETERS
        text = (resources.files('spacecraft_nodes') / 'config' / f'{role}.yaml').read_text()
        params = yaml.safe_load(text)[role]['ros__parameters']
        assert params.pop('use_sim_time') is True
        assert params == declared, f'config/{role}.yaml is out of date with {module}.PARAMETERS'
