"""A plugin that leaves a marker file when it is imported (plugins load only when a command needs them)."""
from pathlib import Path

Path("plugin_was_imported").write_text("imported\n")
