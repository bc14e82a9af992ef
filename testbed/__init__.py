"""The Anticipation Testbed: runner, metrics, reports and the ``testbed`` command line."""

__version__ = "0.1.0"
