"""The secrets of one run: the roster's run secret, and the link's key file and run nonce.

:func:`prepare_run_secrets` makes a private directory (mode 0700) for the run, writes a fresh run
secret there (0600, :mod:`spacecraft_nodes.graph.trust`) and, with ``link.security.enabled``, a
fresh key file (0600) unless the scenario names one (``link.security.key_file``, checked here so a
bad file is one error line before any node starts), and draws the run nonce from which the nodes
derive the session keys (:mod:`spacecraft_nodes.core.sdls`).  Nothing comes from the scenario's
seed.  :meth:`RunSecrets.remove` deletes the directory when the run ends (a key file the user
supplied is never touched).
"""
from __future__ import annotations

import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

from spacecraft_nodes.core.sdls import create_key_file, load_key_file, new_run_nonce
from spacecraft_nodes.graph.trust import RUN_SECRET_ENV, create_secret_file

__all__ = ['RunSecrets', 'prepare_run_secrets']


@dataclass(frozen=True)
class RunSecrets:
    directory: Path
    secret_file: Path
    key_file: Path | None = None     # None: link.security is off
    run_nonce: str = ''

    def environment(self) -> dict:
        """Variables every process of the run gets (the path of the run secret, not the secret)."""
        return {RUN_SECRET_ENV: str(self.secret_file)}

    def link_parameters(self) -> dict:
        """The ``link.security.*`` parameters the plant and the controller need."""
        if self.key_file is None:
            return {}
        return {'link.security.key_file': str(self.key_file), 'link.security.run_nonce': self.run_nonce}

    def remove(self) -> None:
        shutil.rmtree(self.directory, ignore_errors=True)


def prepare_run_secrets(link_security: bool = False, key_file=None) -> RunSecrets:
    """Create the run's secrets (see the module docstring); raises ``KeyFileError`` for a bad
    user key file."""
    if link_security and key_file:
        load_key_file(key_file)
    directory = Path(tempfile.mkdtemp(prefix='spacecraft_nodes-run-'))   # mode 0700
    try:
        secret_file = directory / 'run.secret'
        create_secret_file(secret_file)
        if not link_security:
            return RunSecrets(directory, secret_file)
        if key_file:
            key_path = Path(key_file).resolve()
        else:
            key_path = directory / 'link_keys.json'
            create_key_file(key_path)
        return RunSecrets(directory, secret_file, key_path, new_run_nonce().hex())
    except BaseException:
        shutil.rmtree(directory, ignore_errors=True)
        raise
