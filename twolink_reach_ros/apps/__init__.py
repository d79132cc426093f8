"""The command-line tools: ``twolink_reach``, ``replay`` and ``demo``."""
