"""``python -m planner_cli`` = the ``planner`` command."""
import sys

from . import main

sys.exit(main())
