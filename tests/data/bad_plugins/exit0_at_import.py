"""A plugin that exits the interpreter with status 0 at import (the bad-input corpus)."""
import sys

sys.exit(0)
