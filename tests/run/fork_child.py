"""A stand-in node module for tests/run/test_forkserver.py: a ``main(args)`` like a node module's,
whose behaviour the environment chooses (FORK_TEST_MODE: '', 'sleep', 'raise', 'fd')."""
import os
import sys
import time


def main(args=None):
    print('args', ' '.join(args[1:]), 'argv', ' '.join(sys.argv[1:]))
    print('env', os.environ.get('FORK_TEST_VALUE'))
    sys.stderr.write('on stderr\n')
    mode = os.environ.get('FORK_TEST_MODE', '')
    if mode == 'sleep':
        time.sleep(60)
    elif mode == 'raise':
        raise RuntimeError('broken node')
    elif mode == 'fd':
        os.write(int(os.environ['FORK_TEST_FD']), b'through the fd')
    sys.exit(int(os.environ.get('FORK_TEST_CODE', '0')))
