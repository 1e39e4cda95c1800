"""The ``surveyor`` command: thin wrappers that parse, call the library and report."""
