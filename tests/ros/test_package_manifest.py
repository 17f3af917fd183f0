"""package.xml declares every third-party module the package imports at run time."""
from __future__ import annotations

import ast
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

# import name -> the package.xml dependency that provides it
PROVIDED_BY = {
    'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'yaml': 'python3-yaml',
    'matplotlib': 'python3-matplotlib', 'pydantic': 'python3-pydantic',
    'pydantic_core': 'python3-pydantic', 'cryptography': 'python3-cryptography',
    'tqdm': 'python3-tqdm', 'rosbags': 'python3-rosbags-pip', 'mcap': 'python3-mcap-pip',
    'distributed': 'python3-distributed-pip', 'foxglove': 'python3-foxglove-sdk-pip',
}


def _imported_top_level_modules() -> set[str]:
    names = set()
    for path in (ROOT / 'spacecraft_nodes').rglob('*.py'):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names.update(a.name.split('.')[0] for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split('.')[0])
    return names - set(sys.stdlib_module_names) - {'spacecraft_nodes', '__future__'}


def test_every_runtime_import_is_an_exec_depend():
    declared = {e.text for e in ET.parse(ROOT / 'package.xml').getroot().iter('exec_depend')}
    missing = sorted(m for m in _imported_top_level_modules() if PROVIDED_BY.get(m, m) not in declared)
    assert missing == []


def test_every_exec_depend_is_used():
    used = {PROVIDED_BY.get(m, m) for m in _imported_top_level_modules()}
    declared = {e.text for e in ET.parse(ROOT / 'package.xml').getroot().iter('exec_depend')}
    assert sorted(declared - used) == []
