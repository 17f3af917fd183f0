"""The sweeps' progress bar: counts, labels, and node console output kept out of it."""
import io
import os
import sys

from spacecraft_nodes.progress import SweepProgress


def test_the_bar_counts_to_the_total_and_names_the_last_unit():
    stream = io.StringIO()
    with SweepProgress('demo', 3, unit='case', stream=stream) as progress:
        for done in (1, 2, 3):
            progress(done, 3, f'case {done}')
    text = stream.getvalue()
    assert '[demo]' in text and '3/3' in text and 'case 3' in text


def test_console_lines_written_to_stderr_go_to_the_log_not_into_the_bar(tmp_path, capfd):
    log = tmp_path / 'sweep.log'
    with SweepProgress('graph', 1, log_path=log) as progress:
        os.write(sys.__stderr__.fileno(), b'[INFO] [plant]: tick 1\n')     # as rcutils writes
        progress(1, 1, 'done')
    err = capfd.readouterr().err
    assert '[INFO]' not in err and '1/1' in err
    assert log.read_text() == '[INFO] [plant]: tick 1\n'
    os.write(sys.__stderr__.fileno(), b'after\n')                          # stderr restored
    assert capfd.readouterr().err == 'after\n'
