"""A few cells of the attack-surface matrix, each from a run."""
import pytest

from spacecraft_nodes.run.attack_matrix import format_table, run_cell


@pytest.fixture(scope='module')
def cells(tmp_path_factory):
    work = tmp_path_factory.mktemp('matrix')
    cache = {}
    return {(a, d): run_cell(a, d, work, cache) for a, d in (
        ('sensor-bias', 'none'), ('sensor-bias', 'sdls'), ('rogue-torque', 'none'), ('rogue-torque', 'rings'))}


def test_a_link_attack_is_undetected_without_defences_and_blocked_by_sdls(cells):
    none, sdls = cells[('sensor-bias', 'none')], cells[('sensor-bias', 'sdls')]
    assert none.outcome == 'undetected' and none.refused_frames == 0
    assert sdls.outcome == 'blocked' and sdls.refused_frames == 301     # every sample from 20 s to 50 s
    # blocked is not harmless: the loop lost its samples (the plant holds its last torque)
    assert sdls.final_error_deg > 1.0 and none.final_error_deg > 1.0


def test_a_rogue_participant_is_blocked_by_the_roster_only(cells):
    none, rings = cells[('rogue-torque', 'none')], cells[('rogue-torque', 'rings')]
    assert none.outcome == 'undetected' and none.final_error_deg > 100.0   # 0.5 N m held on pitch
    assert rings.outcome == 'blocked' and rings.final_error_deg < 1.0
    assert 'forged' in rings.detail and 'forged 0 ' not in rings.detail


def test_table_lists_every_cell(cells):
    table = format_table(list(cells.values()))
    assert table.splitlines()[0].split() == ['attack', 'none', 'sdls', 'rings']
    assert 'blocked, ' in table and 'undetected, ' in table
