"""SDLS-style frames: AES-256-GCM against published vectors, the anti-replay window, tampering,
wrong SPI, truncation, key files."""
import json
import os
import stat

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from spacecraft_nodes.core import sdls
from spacecraft_nodes.core.sdls import (
    DEFAULT_SPI, HEADER_OCTETS, MAC_OCTETS, OVERHEAD_OCTETS, FrameReceiver, FrameSender,
    KeyFileError, SdlsError, SecurityAssociation, SecurityHeader, aead_open, aead_seal,
    create_key_file, load_key_file, new_run_nonce, parse_header, session_association,
)

h = bytes.fromhex

# -- published AES-256-GCM vectors --------------------------------------------------------------
# (key, iv, plaintext, aad, ciphertext, tag), hex
# * McGrew & Viega, "The Galois/Counter Mode of Operation (GCM)", test cases 13-16 (256-bit key).
# * NIST CAVP gcmEncryptExtIV256.rsp, first vector of [PTlen=0, AADlen=128] and of
#   [PTlen=128, AADlen=0].
# * NASA CryptoLib test/unit/et_dt_validation.c, NIST_ENC_VALIDATION AES_GCM_256_IV_96_PT_128_TEST_0
#   (the data field of the frame it checks; CryptoLib compares the ciphertext only).
_K15 = 'feffe9928665731c6d6a8f9467308308' * 2
_P15 = ('d9313225f88406e5a55909c5aff5269a86a7a9531534f7da2e4c303d8a318a72'
        '1c3c0c95956809532fcf0e2449a6b525b16aedf5aa0de657ba637b391aafd255')
_C15 = ('522dc1f099567d07f47f37a32a84427d643a8cdcbfe5c0c97598a2bd2555d1aa'
        '8cb08e48590dbb3da7b08b1056828838c5f61e6393ba7a0abcc9f662898015ad')
VECTORS = {
    'gcm-spec-13': ('00' * 32, '00' * 12, '', '', '', '530f8afbc74536b9a963b4f1c4cb738b'),
    'gcm-spec-14': ('00' * 32, '00' * 12, '00' * 16, '', 'cea7403d4d606b6e074ec5d3baf39d18',
                    'd0d1c8a799996bf0265b98b5d48ab919'),
    'gcm-spec-15': (_K15, 'cafebabefacedbaddecaf888', _P15, '', _C15, 'b094dac5d93471bdec1a502270e3cc6c'),
    'gcm-spec-16': (_K15, 'cafebabefacedbaddecaf888', _P15[:120], 'feedfacedeadbeeffeedfacedeadbeefabaddad2',
                    _C15[:120], '76fc6ece0f4e1768cddf8853bb2d551b'),
    'nist-cavp-aad': ('78dc4e0aaf52d935c3c01eea57428f00ca1fd475f5da86a49c8dd73d68c8e223',
                      'd79cf22d504cc793c3fb6c8a', '', 'b96baa8c1c75a671bfb2d08d06be5f36', '',
                      '3e5d486aa2e30b22e040b85723a06e76'),
    'nist-cavp-pt': ('31bdadd96698c204aa9ce1448ea94ae1fb4a9a0b3c9d773b51bb1822666b8f22',
                     '0d18e06c7c725ac9e362e1ce', '2db5168e932556f8089a0622981d017d', '',
                     'fa4362189661d163fcd6a56d8bf0405a', 'd636ac1bbedd5cc3ee727dc2ab4a9489'),
}


@pytest.mark.parametrize('name', sorted(VECTORS))
def test_aead_matches_published_vectors(name):
    k, iv, p, a, c, t = map(h, VECTORS[name])
    assert aead_seal(k, iv, p, a) == (c, t)
    assert aead_open(k, iv, c, t, a) == p
    assert aead_open(k, iv, c, bytes(16), a) is None


def test_cryptolib_ciphertext_vector():
    k = h('ef9f9284cf599eac3b119905a7d18851e7e374cf63aea04358586b0f757670f8')
    c, _ = aead_seal(k, h('b6ac8e4963f49207ffd6374c'), h('722ee47da4b77424733546c2d400c4e5'))
    assert c == h('1224dfefb72a20d49e09256908874979')


def test_cryptolib_sdls_frames_verify():
    """Two frames that NASA CryptoLib's unit tests process (TC transfer frames: primary header 5,
    segment header 1, SPI 2, IV 12, ..., MAC 16, FECF 2 octets), opened with this module's AEAD.

    * DT_VALIDATION AUTH_DECRYPTION_TEST (SA 4, encryption + authentication): the AAD is the header
      up to the IV under an all-zero authentication bit mask, i.e. 20 zero octets.
    * NIST_DEC_MAC_VALIDATION AES_GCM_256_IV_96_PT_128_TEST_0 (SA 9, authentication only, mask all
      ones): the MAC is GMAC over everything before it, with a 2-octet anti-replay field after the IV.
    """
    frame = h('2003043400FF0004000000000000000000000001'
              '7E1D8EEA8D45CEBA17888E0CDCD747DC78E5F372F997F2A63AA5DFC168395DC987')
    spi, iv, ct, mac = frame[6:8], frame[8:20], frame[20:-18], frame[-18:-2]
    assert int.from_bytes(spi, 'big') == 4 and int.from_bytes(iv, 'big') == 1  # IV = sequence number
    assert aead_open(h('FEDCBA9876543210' * 4), iv, ct, mac, bytes(20)) == h('1880d2ca0008197f0b0031000039c5')
    tampered = ct[:3] + bytes([ct[3] ^ 1]) + ct[4:]
    assert aead_open(h('FEDCBA9876543210' * 4), iv, tampered, mac, bytes(20)) is None

    frame = h('2003003700FF0009D79CF22D504CC793C3FB6C8A0000722ee47da4b77424733546c2d400c4e5'
              'E7BB31D506998FCBDA078E66D5680194B401')
    key = h('78dc4e0aaf52d935c3c01eea57428f00ca1fd475f5da86a49c8dd73d68c8e223')
    assert aead_open(key, frame[8:20], b'', frame[-18:-2], frame[:-18]) == b''


def test_frame_layout_is_header_ciphertext_mac_under_the_published_primitive():
    """A frame is SPI | IV(n) | C | T where (C, T) is GCM of the payload with the header as AAD:
    built here from the vector-checked primitive and the byte layout written out by hand."""
    key = h(VECTORS['gcm-spec-15'][0])
    sa = SecurityAssociation(0x1234, key)
    payload = h(_P15)
    frame = sa.seal(0xFACEDBADDECAF888, payload)
    header = bytes([0x12, 0x34]) + bytes(4) + h('facedbaddecaf888')
    c, t = aead_seal(key, header[2:], payload, header)
    assert frame == header + c + t
    assert len(frame) == len(payload) + OVERHEAD_OCTETS == len(payload) + 2 + 12 + 16
    assert parse_header(frame) == SecurityHeader(0x1234, 0xFACEDBADDECAF888)


# -- the anti-replay rule -----------------------------------------------------------------------

def _pair(window=8, spi=7):
    sa = SecurityAssociation(spi, bytes(range(32)))
    return FrameSender(sa), FrameReceiver(sa, window=window)


def test_in_order_frames_are_accepted_and_payloads_returned():
    tx, rx = _pair()
    for i in range(5):
        r = rx.open(tx.seal(b'sample %d' % i))
        assert r.accepted and r.payload == b'sample %d' % i and r.sequence_number == i + 1
    assert rx.counters.as_dict() == {'accepted': 5, 'malformed': 0, 'unknown_spi': 0, 'bad_mac': 0,
                                     'replayed': 0, 'out_of_window': 0}


def test_exact_replay_duplicate_and_older_frame_are_refused():
    tx, rx = _pair()
    f1, f2, f3 = (tx.seal(b'x%d' % i) for i in range(3))
    assert rx.open(f1).accepted and rx.open(f3).accepted      # f2 lost in transit: a gap is fine
    assert rx.open(f3).reason == 'replayed'                   # exact replay / duplicate
    assert rx.open(f2).reason == 'replayed'                   # reordered, older than the last accepted
    assert rx.last_sequence_number == 3 and rx.counters.replayed == 2


def test_window_bounds_the_jump_and_the_edge_is_inclusive():
    sa = SecurityAssociation(7, bytes(range(32)))
    rx = FrameReceiver(sa, window=8)
    assert rx.open(sa.seal(9, b'')).reason == 'out_of_window'   # 0 + 8 < 9
    assert rx.last_sequence_number == 0
    assert rx.open(sa.seal(8, b'')).accepted                     # 0 < 8 <= 0 + 8
    assert rx.open(sa.seal(16, b'')).accepted
    assert rx.open(sa.seal(25, b'')).reason == 'out_of_window'
    assert rx.counters.out_of_window == 2 and rx.counters.accepted == 2


def test_forged_frame_never_advances_the_stored_sequence_number():
    """A forgery with a high sequence number must not push n_last and lock out authentic frames."""
    tx, rx = _pair(window=100)
    forged = SecurityAssociation(7, bytes(32)).seal(50, b'torque')   # right SPI, wrong key
    assert rx.open(forged).reason == 'bad_mac'
    assert rx.last_sequence_number == 0
    assert rx.open(tx.seal(b'genuine')).accepted


def test_tampered_header_ciphertext_or_mac_is_bad_mac():
    tx, rx = _pair()
    frame = tx.seal(b'\x01' * 32)
    for i in (2, HEADER_OCTETS - 1, HEADER_OCTETS, len(frame) - MAC_OCTETS - 1, len(frame) - 1):
        bad = bytearray(frame)
        bad[i] ^= 0x80
        assert rx.open(bytes(bad)).reason == 'bad_mac', i
    assert rx.open(frame).accepted    # the original still verifies: nothing was consumed


def test_wrong_spi_is_unknown_spi_even_with_a_valid_mac():
    """A frame of the other direction (e.g. a sensor frame reflected onto the command path)."""
    key = bytes(range(32))
    up, down = SecurityAssociation(1, key), SecurityAssociation(2, key)
    rx = FrameReceiver(down)
    assert rx.open(up.seal(1, b'measurement')).reason == 'unknown_spi'
    assert rx.counters.unknown_spi == 1 and rx.last_sequence_number == 0


@pytest.mark.parametrize('cut', [0, 1, HEADER_OCTETS, OVERHEAD_OCTETS - 1])
def test_truncated_frames_are_malformed(cut):
    tx, rx = _pair()
    assert rx.open(tx.seal(b'payload')[:cut]).reason == 'malformed'


def test_truncating_the_data_field_is_bad_mac():
    tx, rx = _pair()
    frame = tx.seal(b'0123456789abcdef')
    assert rx.open(frame[:-1]).reason == 'bad_mac'


@pytest.mark.parametrize('junk', [None, 'a string', 12, [1, 2], b'\x00' * 5000])
def test_non_frames_and_oversized_frames_are_malformed_not_exceptions(junk):
    _, rx = _pair()
    assert rx.open(junk).reason == 'malformed'
    assert rx.counters.malformed == 1


def test_bytearray_and_memoryview_frames_are_accepted():
    tx, rx = _pair()
    assert rx.open(bytearray(tx.seal(b'a'))).accepted
    assert rx.open(memoryview(tx.seal(b'b'))).payload == b'b'


@settings(max_examples=300, deadline=None)
@given(payload=st.binary(max_size=96), flips=st.lists(
    st.tuples(st.integers(min_value=0), st.integers(min_value=1, max_value=255)), min_size=1, max_size=4))
def test_any_tampering_is_rejected(payload, flips):
    sa = SecurityAssociation(3, bytes(range(1, 33)))
    frame = bytearray(sa.seal(1, payload))
    for pos, mask in flips:
        frame[pos % len(frame)] ^= mask
    if bytes(frame) == sa.seal(1, payload):   # flips that cancel out leave the frame intact
        return
    r = FrameReceiver(sa).open(bytes(frame))
    assert not r.accepted and r.payload is None
    assert r.reason in ('bad_mac', 'unknown_spi')


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=200))
def test_random_octets_never_open(octets):
    r = FrameReceiver(SecurityAssociation(1, bytes(32))).open(octets)
    assert not r.accepted and r.reason in sdls.REJECTION_REASONS


def test_parameter_validation():
    with pytest.raises(SdlsError, match='SPI must be an integer in 1..65534'):
        SecurityAssociation(0, bytes(32))
    with pytest.raises(SdlsError, match='an AES-256 key is 32 octets, got 16 octets'):
        SecurityAssociation(1, bytes(16))
    with pytest.raises(SdlsError, match='replay window must be an integer >= 1'):
        FrameReceiver(SecurityAssociation(1, bytes(32)), window=0)
    with pytest.raises(SdlsError, match='sequence number must be an integer'):
        SecurityAssociation(1, bytes(32)).seal(-1, b'')
    assert repr(SecurityAssociation(1, bytes(range(32)))) == 'SecurityAssociation(spi=1)'  # key hidden


# -- session keys and key files -----------------------------------------------------------------

def test_session_keys_differ_per_run_and_per_direction():
    master = SecurityAssociation(1, bytes(range(32)))
    n1, n2 = new_run_nonce(), new_run_nonce()
    assert n1 != n2 and len(n1) == 16
    k1 = session_association(master, n1, 'uplink')
    assert k1.spi == 1 and k1.key != master.key
    assert session_association(master, n1, 'uplink') == k1               # deterministic given the nonce
    assert session_association(master, n2, 'uplink').key != k1.key
    assert session_association(master, n1, 'downlink').key != k1.key
    # HKDF-SHA256 (RFC 5869) as an independent derivation with hmac from the standard library
    import hashlib
    import hmac
    info = b'spacecraft_nodes sdls session key uplink' + (1).to_bytes(2, 'big')
    prk = hmac.new(n1, master.key, hashlib.sha256).digest()
    okm = hmac.new(prk, info + b'\x01', hashlib.sha256).digest()
    assert k1.key == okm


def test_key_file_round_trip_mode_0600_and_no_overwrite(tmp_path):
    path = tmp_path / 'keys.json'
    created = create_key_file(path)
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o600
    loaded = load_key_file(path)
    assert loaded.associations == created.associations
    assert {d: sa.spi for d, sa in loaded.associations.items()} == DEFAULT_SPI
    assert created.association('uplink').key != created.association('downlink').key
    assert create_key_file(tmp_path / 'other.json').association('uplink').key != created.association('uplink').key
    with pytest.raises(KeyFileError, match='already exists'):
        create_key_file(path)


def _write(path, doc, mode=0o600):
    path.write_text(doc if isinstance(doc, str) else json.dumps(doc))
    os.chmod(path, mode)
    return path


def _good_doc():
    return {'format': 'spacecraft_nodes/sdls-keys/1',
            'associations': {'uplink': {'spi': 1, 'key': '11' * 32}, 'downlink': {'spi': 2, 'key': '22' * 32}}}


@pytest.mark.parametrize('mutate, message', [
    (lambda d: d.update(format='v0'), 'expected "format"'),
    (lambda d: d['associations'].pop('downlink'), 'must name exactly'),
    (lambda d: d['associations']['uplink'].update(key='abc'), 'associations.uplink.key must be 64 hex digits'),
    (lambda d: d['associations']['uplink'].update(key='zz' * 32), 'associations.uplink.key must be 64 hex digits'),
    (lambda d: d['associations']['downlink'].update(spi=70000), 'associations.downlink: SPI must be'),
    (lambda d: d['associations']['downlink'].update(spi=1), 'need different SPIs'),
    (lambda d: d['associations']['downlink'].update(extra=1), 'associations.downlink must be'),
])
def test_bad_key_files_give_one_line_errors(tmp_path, mutate, message):
    doc = _good_doc()
    mutate(doc)
    with pytest.raises(KeyFileError, match=message) as exc:
        load_key_file(_write(tmp_path / 'k.json', doc))
    assert '\n' not in str(exc.value) and str(tmp_path / 'k.json') in str(exc.value)


def test_key_file_defects_of_the_file_itself(tmp_path):
    with pytest.raises(KeyFileError, match='does not exist'):
        load_key_file(tmp_path / 'missing.json')
    with pytest.raises(KeyFileError, match='is not a regular file'):
        load_key_file(tmp_path)
    with pytest.raises(KeyFileError, match=r'accessible by group or others \(mode 0644\); run chmod 600'):
        load_key_file(_write(tmp_path / 'open.json', _good_doc(), 0o644))
    with pytest.raises(KeyFileError, match='is not valid JSON'):
        load_key_file(_write(tmp_path / 'junk.json', '{"format": '))
    assert load_key_file(_write(tmp_path / 'ok.json', _good_doc())).association('uplink').key == b'\x11' * 32


@pytest.mark.skipif(os.geteuid() == 0, reason='root reads any file')
def test_unreadable_key_file(tmp_path):
    path = _write(tmp_path / 'k.json', _good_doc(), 0o000)
    with pytest.raises(KeyFileError, match='cannot read key file'):
        load_key_file(path)


# -- the primary header and the sample payload --------------------------------------------------

def test_primary_header_is_clear_but_authenticated():
    from spacecraft_nodes.core.link_payload import frame_time_ns, time_header
    sa = SecurityAssociation(5, bytes(range(32)))
    tx, rx = FrameSender(sa), FrameReceiver(sa, primary_header_octets=8)
    frame = tx.seal(b'values', time_header(1_500_000_000))
    assert frame[:8] == (1_500_000_000).to_bytes(8, 'big') and frame_time_ns(frame) == 1_500_000_000
    assert parse_header(frame, 8) == SecurityHeader(5, 1)
    key, header = sa.key, frame[:8 + HEADER_OCTETS]
    assert frame == header + b''.join(aead_seal(key, header[-12:], b'values', header))
    late = bytearray(frame)
    late[7] ^= 1                                   # the network moves the sample time by 1 ns
    assert rx.open(bytes(late)).reason == 'bad_mac'
    r = rx.open(frame)
    assert r.accepted and r.payload == b'values' and r.primary_header == frame[:8]
    assert rx.open(frame[:8 + OVERHEAD_OCTETS - 1]).reason == 'malformed'


def test_sample_payload_layout_and_round_trip():
    import struct

    import numpy as np

    from spacecraft_nodes.core.link_payload import PayloadError, pack_values, unpack_values
    p = pack_values([0.5, -1.25, 3.0])
    assert p == struct.pack('>3d', 0.5, -1.25, 3.0) and len(p) == 24
    v = unpack_values(p, 3)
    assert np.array_equal(v, [0.5, -1.25, 3.0]) and v.dtype == float
    with pytest.raises(PayloadError, match=r'expected 6 values \(48 octets\), got 24 octets'):
        unpack_values(p, 6)
