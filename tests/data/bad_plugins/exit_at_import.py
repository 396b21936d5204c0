"""A plugin that exits the interpreter at import (the bad-input corpus)."""
import sys

sys.exit(3)
