"""A plugin that raises KeyboardInterrupt at import (the bad-input corpus)."""
raise KeyboardInterrupt
