"""``python -m impact_bringup.study``: the study command (:func:`impact_bringup.study.cli.main`)."""

import sys

from impact_bringup.study.cli import main

sys.exit(main())
