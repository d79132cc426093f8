"""``python -m twolink_reach_ros``: the ``twolink_reach`` command line."""

import sys

from twolink_reach_ros.apps.entry import main

sys.exit(main())
