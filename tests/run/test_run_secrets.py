"""Each run's secrets: private directory, fresh secret and keys, a user key file checked up front."""
import os
import stat

import pytest

from spacecraft_nodes.core.sdls import KeyFileError, create_key_file, load_key_file
from spacecraft_nodes.graph.trust import RUN_SECRET_ENV, load_secret_file
from spacecraft_nodes.run.run_secrets import prepare_run_secrets


def test_fresh_secrets_per_run_in_a_private_directory():
    a, b = prepare_run_secrets(link_security=True), prepare_run_secrets(link_security=True)
    try:
        assert stat.S_IMODE(os.stat(a.directory).st_mode) == 0o700
        assert stat.S_IMODE(os.stat(a.secret_file).st_mode) == 0o600
        assert stat.S_IMODE(os.stat(a.key_file).st_mode) == 0o600
        assert load_secret_file(a.secret_file) != load_secret_file(b.secret_file)
        assert load_key_file(a.key_file).association('uplink').key != load_key_file(b.key_file).association('uplink').key
        assert a.run_nonce != b.run_nonce and len(bytes.fromhex(a.run_nonce)) == 16
        assert a.environment() == {RUN_SECRET_ENV: str(a.secret_file)}
        assert a.link_parameters() == {'link.security.key_file': str(a.key_file),
                                       'link.security.run_nonce': a.run_nonce}
    finally:
        a.remove()
        b.remove()
    assert not a.directory.exists()


def test_security_off_has_only_the_run_secret():
    s = prepare_run_secrets()
    try:
        assert s.key_file is None and s.link_parameters() == {} and s.secret_file.is_file()
    finally:
        s.remove()


def test_user_key_file_is_used_checked_and_kept(tmp_path):
    user = tmp_path / 'mine.json'
    create_key_file(user)
    s = prepare_run_secrets(link_security=True, key_file=str(user))
    s.remove()
    assert s.key_file == user.resolve() and user.exists()
    os.chmod(user, 0o644)
    with pytest.raises(KeyFileError, match='accessible by group or others'):
        prepare_run_secrets(link_security=True, key_file=str(user))
