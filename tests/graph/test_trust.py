"""The run's roster: only participants that hold the run secret, proven from their own GUID prefix."""
import os
import stat

import pytest

from spacecraft_nodes.graph.trust import (
    RUN_SECRET_ENV, Roster, TrustError, create_secret_file, gid_prefix, hello, identity,
    load_secret_file, parse_announcement, secret_from_environment, sign, verify,
)

SECRET = bytes(range(32))
PLANT_GID = {'implementation_identifier': 'rmw_fastrtps_cpp', 'data': bytes.fromhex('010f78fd7b36c8da00000000' + '00001403')}
DRIVER_GID = {'implementation_identifier': 'rmw_fastrtps_cpp', 'data': bytes.fromhex('010f78fd11223344' + '00000000' + '00000503')}
ROGUE_GID = {'implementation_identifier': 'rmw_fastrtps_cpp', 'data': bytes.fromhex('010f78fd99887766' + '00000000' + '00001403')}


def _other_publisher(gid, entity='00001503'):
    """Another writer of the same participant: same 12-octet prefix, other entity id."""
    return {**gid, 'data': gid['data'][:12] + bytes.fromhex(entity)}


def _join(roster, gid):
    """What a node does: publish a hello, receive it back with its own GID, publish its identity."""
    assert roster.on_announcement(roster.hello(), gid) == 'learnt own prefix'
    return roster.identity()


def test_hmac_tag_is_rfc2104_hmac_sha256():
    import hashlib
    import hmac
    assert sign(SECRET, 'ctx', b'body') == hmac.new(SECRET, b'ctx\x00body', hashlib.sha256).hexdigest()
    assert verify(SECRET, 'ctx', b'body', sign(SECRET, 'ctx', b'body'))
    assert not verify(SECRET, 'other', b'body', sign(SECRET, 'ctx', b'body'))
    assert not verify(SECRET, 'ctx', b'body', None) and not verify(SECRET, 'ctx', b'body', 'ab')


def test_gid_prefix():
    assert gid_prefix(PLANT_GID) == PLANT_GID['data'][:12]
    assert gid_prefix(list(PLANT_GID['data'])) == PLANT_GID['data'][:12]
    assert gid_prefix(None) is None and gid_prefix({'data': b'short'}) is None and gid_prefix('x') is None


def test_participants_that_prove_the_secret_are_admitted_for_their_roles_only():
    plant, driver = Roster(SECRET, ['plant']), Roster(SECRET, ['sim_driver', 'recorder'])
    plant_identity, driver_identity = _join(plant, PLANT_GID), _join(driver, DRIVER_GID)
    assert plant.missing(['plant', 'sim_driver']) == ['sim_driver']
    assert plant.on_announcement(driver_identity, _other_publisher(DRIVER_GID)) == 'trusted'
    assert driver.on_announcement(plant_identity, PLANT_GID) == 'trusted'
    assert plant.missing(['plant', 'sim_driver', 'recorder']) == []
    # /clock (published by sim_driver) from any of the driver participant's writers
    assert plant.admits(_other_publisher(DRIVER_GID, '00002003'), {'sim_driver'})
    # the plant's participant may not publish the driver's topics, nor a stranger anything
    assert not driver.admits(PLANT_GID, {'sim_driver'})
    assert driver.admits(PLANT_GID, {'plant'})
    assert not plant.admits(ROGUE_GID, {'sim_driver'}) and not plant.admits(None, {'sim_driver'})


def test_a_stranger_cannot_join():
    plant = Roster(SECRET, ['plant'])
    _join(plant, PLANT_GID)
    rogue = Roster(os.urandom(32), ['sim_driver'])           # its own secret: tags do not verify
    _join(rogue, ROGUE_GID)
    with pytest.raises(TrustError, match='does not verify'):
        plant.on_announcement(rogue.identity(), ROGUE_GID)
    # a captured genuine identity replayed from the stranger's participant
    driver = Roster(SECRET, ['sim_driver'])
    captured = _join(driver, DRIVER_GID)
    with pytest.raises(TrustError, match='replayed from another participant'):
        plant.on_announcement(captured, ROGUE_GID)
    # a captured hello replayed later does not make anyone learn a prefix
    text = hello(SECRET, ['sim_driver'])[0]
    assert plant.on_announcement(text, ROGUE_GID) is None
    assert plant.trusted_roles() == {'plant'} and plant.rejected == 2
    # a forged identity that edits the roles of a genuine one
    forged = captured.replace('"sim_driver"', '"plant"')
    with pytest.raises(TrustError, match='does not verify'):
        plant.on_announcement(forged, DRIVER_GID)


def test_own_prefix_is_learnt_once():
    plant = Roster(SECRET, ['plant'])
    text = plant.hello()
    assert plant.on_announcement(text, PLANT_GID) == 'learnt own prefix'
    assert plant.on_announcement(text, ROGUE_GID) is None      # the same hello replayed by a stranger
    assert plant.own_prefix == PLANT_GID['data'][:12] and not plant.admits(ROGUE_GID, {'plant'})


@pytest.mark.parametrize('text, reason', [
    (None, 'oversized or non-text'), ('x' * 5000, 'oversized'), ('{', 'not JSON'), ('[]', 'not a JSON object'),
    ('{"kind": "identity", "roles": ["a"]}', 'unknown kind or fields'),
    ('{"kind": "hello", "roles": [], "nonce": "n", "tag": "00"}', 'roles must be a non-empty list'),
    ('{"kind": "hello", "roles": ["Bad Role"], "nonce": "n", "tag": "00"}', 'roles must be'),
])
def test_malformed_announcements(text, reason):
    with pytest.raises(TrustError, match=reason):
        parse_announcement(SECRET, text)


def test_identity_round_trip():
    prefix = bytes(range(12))
    ann = parse_announcement(SECRET, identity(SECRET, ['network'], prefix))
    assert ann.roles == ('network',) and ann.prefix == prefix


def test_disabled_roster_admits_everyone():
    r = Roster(None, ['plant'])
    assert r.admits(ROGUE_GID, {'sim_driver'}) and r.missing(['sim_driver']) == []
    assert r.on_announcement('junk', ROGUE_GID) is None


def test_secret_file(tmp_path):
    path = tmp_path / 'run.secret'
    secret = create_secret_file(path)
    assert len(secret) == 32 and stat.S_IMODE(os.stat(path).st_mode) == 0o600
    assert load_secret_file(path) == secret
    assert secret_from_environment({RUN_SECRET_ENV: str(path)}) == secret
    assert secret_from_environment({}) is None
    assert create_secret_file(tmp_path / 'other') != secret
    with pytest.raises(TrustError, match='cannot create run secret file'):
        create_secret_file(path)
    os.chmod(path, 0o640)
    with pytest.raises(TrustError, match=r'accessible by group or others \(mode 0640\)'):
        load_secret_file(path)
    (tmp_path / 'short').write_text('abcd')
    os.chmod(tmp_path / 'short', 0o600)
    with pytest.raises(TrustError, match='must hold 64 hex digits'):
        load_secret_file(tmp_path / 'short')
    with pytest.raises(TrustError, match='does not exist'):
        load_secret_file(tmp_path / 'missing')
