"""Silence what compiled extensions write to the process's stdout (file descriptor 1)."""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def silenced_c_stdout() -> Iterator[None]:
    """Within the block, writes to fd 1 (C/C++ ``printf``/``std::cout``) go to /dev/null."""
    sys.stdout.flush()
    saved = os.dup(1)
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(null)
