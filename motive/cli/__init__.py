"""The ``motive`` command line."""
