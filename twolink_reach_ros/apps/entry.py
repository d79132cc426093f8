"""
The console script ``twolink_reach``: Ctrl-C is exit code 130 from its first instant.

The command line (:mod:`cli`) loads the planner and numpy, which takes a
good part of a second; a Ctrl-C then would end the process with Python's
traceback. This module imports nothing heavy: it turns a KeyboardInterrupt
raised at any moment into exit code 130, and for ``send`` it takes SIGINT
back when it was inherited as ignored (as rclpy does for its nodes:
docs/command-line.md, Ctrl-C), before the rest is loaded.
"""

import signal
import sys

from twolink_reach_ros.apps.ctrl_c import exit_interrupted


def main(argv: 'list[str] | None' = None) -> int:
    """Run ``twolink_reach`` (:func:`cli.main`); return its exit code, 130 on Ctrl-C."""
    argv = list(sys.argv[1:] if argv is None else argv)
    ignored = signal.getsignal(signal.SIGINT) == signal.SIG_IGN and argv[:1] != ['send']
    if not ignored:
        # while the modules load, a KeyboardInterrupt raised inside an extension's own
        # import (numpy's) comes out as an ImportError: end at once instead
        signal.signal(signal.SIGINT, exit_interrupted)
    try:
        from twolink_reach_ros.apps.cli import main as command_line
        if not ignored:
            signal.signal(signal.SIGINT, signal.default_int_handler)
        return int(command_line(argv))
    except KeyboardInterrupt:
        return 128 + signal.SIGINT


if __name__ == '__main__':
    sys.exit(main())
