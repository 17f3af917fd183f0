"""Reading YAML: PyYAML's safe loader with libyaml's parser where PyYAML was built with it.

The same documents as ``yaml.safe_load`` (the constructors are the safe ones either way), several
times faster on the contract, the scenarios and a bag's metadata, which every run reads; PyYAML's
pure-Python parser is the fallback.
"""
from __future__ import annotations

import yaml

__all__ = ['load_yaml', 'SafeLoader']

#: libyaml's safe loader, else PyYAML's own.
SafeLoader = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)


def load_yaml(stream):
    """``yaml.safe_load(stream)`` (text or a file) with :data:`SafeLoader`."""
    return yaml.load(stream, Loader=SafeLoader)
