"""Reading YAML: PyYAML's safe loader with libyaml's parser where PyYAML was built with it.

The same documents as ``yaml.safe_load`` (the constructors are the safe ones either way), several
times faster on the files the package ships or writes and reads back at every run: the topic
contract, a bag's metadata (and the scenario recorded in it), the report's reference.  PyYAML's pure-Python
parser is the fallback.  Files users write (scenarios, ``--set`` values, campaigns, formations) keep
``yaml.safe_load``: its error marks are the line numbers their one-line errors quote, and it
refuses pathologically deep nesting with a ``RecursionError`` the loaders turn into such an error.
"""
from __future__ import annotations

import yaml

__all__ = ['load_yaml', 'SafeLoader']

#: libyaml's safe loader, else PyYAML's own.
SafeLoader = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)


def load_yaml(stream):
    """``yaml.safe_load(stream)`` (text or a file) with :data:`SafeLoader`."""
    return yaml.load(stream, Loader=SafeLoader)
