import sys

from debris_suite.cli import entry_point

sys.exit(entry_point())
