"""Ctrl-C before anything is started: the process ends at once with exit code 130."""

import os
import signal


def exit_interrupted(signum: int, frame: object) -> None:
    """
    End the process now with 130: nothing is started yet that needs an ending.

    Installed while modules load: a KeyboardInterrupt raised inside an
    extension's own import (numpy's, rclpy's) would come out as an
    ImportError with its traceback.
    """
    os._exit(128 + signal.SIGINT)
