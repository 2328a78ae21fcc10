"""``python -m planner_core`` = the ``planner`` command."""
import sys

from .cli import main

sys.exit(main())
