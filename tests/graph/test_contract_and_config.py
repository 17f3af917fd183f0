import ast
import importlib.util
import subprocess
import sys
from pathlib import Path

import yaml

from spacecraft_nodes.graph.contract import load_contract, schema_dir
from spacecraft_nodes.graph.node_config import config_text, stale_configs
from spacecraft_nodes.layers import layers
from spacecraft_nodes.scenario import default_node_parameters


def test_contract_types_import_and_roles_are_known():
    c = load_contract()
    for t in c.topics.values():
        assert t.msg_class() is not None
        assert t.publishers, f'{t.name} has no publisher'
        assert t.fields, f'{t.name} documents no fields'
    assert {'plant', 'network', 'controller'} <= set(c.graph_roles())
    for t in c.recorded():
        assert 'recorder' in t.barrier_subscribers


def test_shipped_parameter_files_are_the_generated_defaults():
    assert stale_configs() == [], 'run `spacecraft config --write`'


def test_a_parameter_file_nests_the_dotted_names_at_the_dots():
    params = yaml.safe_load(config_text('plant'))['plant']['ros__parameters']
    assert params['encoding']['eps'] == default_node_parameters()['plant']['encoding.eps'] == 0.15
    assert params['faults']['count'] == 0 and params['use_sim_time'] is True


def test_every_graph_role_declares_the_parameters_its_builder_gives():
    contract = load_contract()
    defaults = default_node_parameters()
    for role in contract.graph_roles(lambda path: True):
        assert role in defaults, f'no parameter builder for role {role!r}'
        assert all(isinstance(k, str) and k == k.strip() for k in defaults[role])


def _imports(module: str) -> set[str]:
    tree = ast.parse(Path(importlib.util.find_spec(module).origin).read_text())
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
    return out


def test_the_base_nodes_import_no_layer():
    layers = ('spacecraft_nodes.encoding', 'spacecraft_nodes.fault_diagnosis',
              'spacecraft_nodes.secure_estimation')
    for module in ('spacecraft_nodes.graph.plant_node', 'spacecraft_nodes.graph.network_node',
                   'spacecraft_nodes.graph.controller_node', 'spacecraft_nodes.graph.detector_node',
                   'spacecraft_nodes.graph.hooks'):
        assert not [m for m in _imports(module) if m.startswith(layers)], module


def test_a_node_process_imports_neither_matplotlib_nor_rosbags():
    code = ('import sys, spacecraft_nodes.graph.plant_node, spacecraft_nodes.graph.network_node, '
            'spacecraft_nodes.graph.controller_node, spacecraft_nodes.graph.detector_node; '
            'print(sorted({m.split(".")[0] for m in sys.modules} & {"matplotlib", "rosbags"}))')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == '[]'


def test_every_layer_declares_what_its_schema_file_names():
    contract = load_contract()
    names = {layer.name for layer in layers()}
    assert names == {p.stem for p in schema_dir().glob('*.yaml')} - {'topics', 'commands', 'link'}
    for layer in layers():
        for role in layer.hooks:
            assert role in ('plant', 'network', 'controller'), (layer.name, role)
        # the schema file declares the hooks the layer registers, no more, no less
        assert set(layer.hooks) == set(contract.hooks[layer.name]), layer.name
        for role in layer.role_parameters:
            assert role in contract.roles, (layer.name, role)
        for kind in layer.command_kinds.values():
            assert kind.target in contract.roles
