"""Command groups of the ``testbed`` CLI, one module each."""
