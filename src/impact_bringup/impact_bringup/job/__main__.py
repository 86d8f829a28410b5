"""``python -m impact_bringup.job``: the main job (:func:`impact_bringup.job.main.main`)."""

import sys

from impact_bringup.job.main import main

sys.exit(main())
