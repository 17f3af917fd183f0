"""Every malformed input gives one line naming the field or file and exit 2, never a traceback."""
from __future__ import annotations

import subprocess
import sys

import pytest

from spacecraft_nodes.run.orchestrator import run_scenario
from spacecraft_nodes.scenario import MAX_TICKS, load_scenario

CLI = [sys.executable, '-m', 'spacecraft_nodes.cli']


@pytest.fixture(scope='module')
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp('inputs')
    (d / 'non_utf8.yaml').write_bytes(b'\xff\xfe\x00name: x\x80\x81')
    (d / 'garbage.yaml').write_bytes(bytes(range(256)) * 3)
    (d / 'deep_list.yaml').write_text('name: x\nduration_s: 1\nplant: ' + '[' * 5000 + ']' * 5000 + '\n')
    (d / 'deep_map.yaml').write_text('name: x\nduration_s: 1\nplant: ' + '{a: ' * 5000 + '1' + '}' * 5000 + '\n')
    (d / 'a_file').write_text('')
    bag = d / 'bag'
    assert run_scenario(load_scenario('step_response', ['duration_s=2']), bag, in_process=True,
                        log=lambda m: None).ok
    return d


# (arguments (with {d} for the fixture folder), what the one line must say)
CASES = {
    'non-UTF-8 scenario': (['run', '{d}/non_utf8.yaml'], 'non_utf8.yaml: not UTF-8'),
    'garbage scenario': (['run', '{d}/garbage.yaml'], 'garbage.yaml'),
    'YAML nested 5000 deep (lists)': (['run', '{d}/deep_list.yaml'], 'deep_list.yaml: nested too deeply'),
    'YAML nested 5000 deep (maps)': (['run', '{d}/deep_map.yaml'], 'deep_map.yaml: nested too deeply'),
    'a directory as scenario': (['run', '{d}'], 'no such file'),
    'overflowing times': (['run', 'step_response', '--set', 'sample_time_s=1e10', '--set', 'duration_s=3e10'],
                          'duration_s: Input should be less than or equal to 10000000'),
    'absurd duration': (['run', 'step_response', '--set', 'duration_s=1e12'], 'duration_s: Input should be less than or equal to 10000000'),
    'too many ticks': (['run', 'step_response', '--set', 'duration_s=9e6'], f'more than the {MAX_TICKS} a run may have'),
    'tiny sample time': (['run', 'step_response', '--set', 'sample_time_s=1e-10'],
                         'sample_time_s: Input should be greater than or equal to 0.000001'),
    'huge sample time': (['run', 'step_response', '--set', 'sample_time_s=1e5'],
                         'sample_time_s: Input should be less than or equal to 3600'),
    'NaN duration': (['run', 'step_response', '--set', 'duration_s=.nan'], 'duration_s'),
    'realtime 1e-300': (['run', 'step_response', '--realtime', '1e-300'], '--realtime must be between 0.001 and 10000'),
    'realtime inf': (['run', 'step_response', '--realtime', 'inf'], '--realtime must be between 0.001 and 10000'),
    'stall timeout 0': (['run', 'step_response', '--stall-timeout', '0'], '--stall-timeout must be between 0.1 and 3600'),
    'negative event index': (['run', 'step_response', '--set', 'events.-1.t_s=1'], "events has no element '-1'"),
    'event index past the end': (['run', 'step_response', '--set', 'events.7.t_s=1'], "events has no element '7'"),
    '--set value nested deep': (['run', 'step_response', '--set', 'plant=' + '[' * 3000 + ']' * 3000], 'nested too deeply'),
    'bag under /proc': (['run', 'step_response', '--bag', '/proc/nope/bag'], 'bag directory /proc/nope/bag: cannot create it'),
    'bag under a file': (['run', 'step_response', '--bag', '{d}/a_file/bag'], 'a_file is a file, not a directory'),
    'bag exists': (['run', 'step_response', '--bag', '{d}/bag'], 'exists already'),
    'plots unwritable': (['analyze', '{d}/bag', '--plots', '/proc/nope'], '--plots /proc/nope: cannot write'),
    'plots onto a file': (['analyze', '{d}/bag', '--plots', '{d}/a_file'], 'a_file: cannot write'),
    'analyze no bag': (['analyze', '{d}/nothing'], 'not a rosbag2 directory'),
    'recover no bag': (['bag', 'recover', '{d}/nothing'], 'no such bag directory'),
    'inject --spec nested 30000 deep': (['inject', 'fault', 'start', 'x', '--spec', '[' * 30000 + ']' * 30000],
                                        '--spec is nested too deeply'),
    'inject --spec map nested deep': (['inject', 'fault', 'start', 'x', '--spec', '{"a":' * 3000 + '1' + '}' * 3000],
                                      'command error'),
}


@pytest.mark.parametrize('name', list(CASES))
def test_bad_input_gives_one_line_and_exit_2(files, name):
    args, expected = CASES[name]
    args = [a.replace('{d}', str(files)) for a in args]
    out = subprocess.run(CLI + args, capture_output=True, text=True, timeout=120)
    lines = out.stderr.strip().splitlines()
    assert out.returncode == 2, out.stderr
    assert len(lines) == 1, out.stderr
    assert 'Traceback' not in out.stderr
    assert expected in lines[0], lines[0]
