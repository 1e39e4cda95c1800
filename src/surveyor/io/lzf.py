"""LZF decompression (the liblzf format PCL's ``binary_compressed`` PCD data uses).

A stream of chunks, each opened by a control byte ``c``: ``c < 32`` is a literal run of
``c + 1`` bytes; otherwise a back reference of length ``(c >> 5) + 2`` (``c >> 5 == 7``: one
more byte is added to the length) at distance ``((c & 31) << 8 | next byte) + 1`` behind the
output position, copied byte by byte (it may overlap what it writes).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray


@njit(cache=True)
def _decompress(src, dst):  # pragma: no cover - numba
    ip = 0
    op = 0
    n_in = src.shape[0]
    n_out = dst.shape[0]
    while ip < n_in:
        ctrl = np.int64(src[ip])
        ip += 1
        if ctrl < 32:
            run = ctrl + 1
            if ip + run > n_in:
                return -1
            if op + run > n_out:
                return -2
            for k in range(run):
                dst[op + k] = src[ip + k]
            ip += run
            op += run
        else:
            length = ctrl >> 5
            if length == 7:
                if ip >= n_in:
                    return -1
                length += np.int64(src[ip])
                ip += 1
            if ip >= n_in:
                return -1
            ref = op - ((ctrl & 31) << 8) - 1 - np.int64(src[ip])
            ip += 1
            length += 2
            if ref < 0:
                return -3
            if op + length > n_out:
                return -2
            for k in range(length):
                dst[op + k] = dst[ref + k]
            op += length
    return op


def lzf_decompress(data: bytes | NDArray[np.uint8], size: int) -> bytes:
    """The ``size`` bytes ``data`` decompresses to; ValueError on corrupt data or wrong size."""
    src = np.frombuffer(data, dtype=np.uint8) if isinstance(data, bytes | bytearray) else data
    dst = np.zeros(size, dtype=np.uint8)
    got = int(_decompress(np.ascontiguousarray(src, dtype=np.uint8), dst))
    reasons = {-1: "the data ends inside a chunk", -2: "the output would exceed the size"}
    if got < 0:
        raise ValueError(reasons.get(got, "a back reference points before the start"))
    if got != size:
        raise ValueError(f"decompressed to {got} bytes, expected {size}")
    return dst.tobytes()
