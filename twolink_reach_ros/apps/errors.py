"""What stops a command of the command-line tools: one line on stderr, exit code 2."""


class CommandError(Exception):
    """What stops the command: one line on stderr, exit code 2."""
