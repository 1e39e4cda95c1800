"""A seeded mutation fuzzer for surveyor's readers (issue #19): the mutator and the runner.

Every input a reader is given must end in a result or one of surveyor's typed errors
(:class:`SurveyorError`); anything else is a *finding*, and an input taking longer than
``HANG_SECONDS`` is a *hang*. The readers and their seed inputs are in ``tests/fuzz_seeds.py``;
``tests/test_fuzz_readers.py`` runs a few hundred inputs per reader, ``benchmarks/bench_fuzz.py``
at least ten thousand. Library code never imports this module.
"""

from __future__ import annotations

import random
import signal
import threading
import time
import traceback
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from surveyor.core.errors import SurveyorError

HANG_SECONDS = 2.0
_INTERESTING_INTS = (0, 1, 0x7F, 0x80, 0xFF, 0x7FFF, 0x8000, 0xFFFF, 0x7FFFFFFF, 0x80000000)
_INTERESTING_INTS += (0xFFFFFFFF, 0xFFFFFFFFFFFFFFFF, 0x7FFFFFFFFFFFFFFF)
_INTERESTING_TOKENS = (b"nan", b"inf", b"-inf", b"-1", b"0", b"-0", b"1e309", b"1e-320", b"")
_INTERESTING_TOKENS += (b"99999999999999999999", b"0x10", b"\x00", b"\xff\xfe", b"\xc3", b"#")
_INTERESTING_TOKENS += (b"[", b"{", b"]", b":", b"- ", b"&a", b"*a", b"!!python/none", b"~")
_INTERESTING_TOKENS += (b"'", b'"', b"\t", b"\r", b"\n", b"2001-02-30", b"1_0", b".inf", b"1e5")


class Hang(BaseException):
    """Raised in the reader by the per-input alarm (a BaseException: ``except Exception`` in a
    reader must not swallow it)."""


@dataclass(frozen=True)
class Target:
    """One reader: the file name inputs are written to, its seed inputs, how to run it."""

    name: str
    filename: str
    seeds: Callable[[Path], list[bytes]]  # valid inputs, built in code (given a scratch folder)
    run: Callable[[Path], object]  # the reader's public entry point on one file
    setup: Callable[[Path], None] | None = None  # side files the input refers to
    text: bool = False  # token-level mutations too
    entry: str = ""  # the entry point, as the benchmark table names it


@dataclass
class Finding:
    reader: str
    kind: str  # exception type name, or "hang"
    where: str  # innermost frame "file:line in function"
    message: str
    data: bytes  # the smallest input seen for this (kind, where)


@dataclass
class Stats:
    reader: str
    inputs: int = 0
    results: int = 0
    typed_errors: int = 0
    seconds: float = 0.0
    findings: dict[tuple[str, str], Finding] = field(default_factory=dict)
    finding_inputs: int = 0
    hangs: int = 0

    @property
    def exceptions(self) -> int:
        return self.finding_inputs - self.hangs


# --- mutator --------------------------------------------------------------------------------


def _tokens(data: bytes) -> list[tuple[int, int]]:
    spans, start = [], None
    for i, b in enumerate(data):
        if b in b" \t\r\n,[]{}:":
            if start is not None:
                spans.append((start, i))
                start = None
        elif start is None:
            start = i
    if start is not None:
        spans.append((start, len(data)))
    return spans


def mutate_once(rng: random.Random, data: bytearray, other: bytes, text: bool) -> bytearray:
    """One random edit of ``data`` (``other`` is a second seed for splicing)."""
    n = len(data)
    op = rng.randrange(10 if text else 8)
    if n == 0:
        op = 2
    if op == 0:  # flip 1-8 bits
        for _ in range(rng.randint(1, 8)):
            data[rng.randrange(n)] ^= 1 << rng.randrange(8)
    elif op == 1:  # random byte
        data[rng.randrange(n)] = rng.randrange(256)
    elif op == 2:  # insert random bytes
        at = rng.randint(0, n)
        data[at:at] = bytes(rng.randrange(256) for _ in range(rng.randint(1, 16)))
    elif op == 3:  # delete a range
        at = rng.randrange(n)
        del data[at : at + rng.randint(1, max(1, n // 8))]
    elif op == 4:  # truncate
        del data[rng.randrange(n) :]
    elif op == 5:  # duplicate a chunk somewhere else
        at = rng.randrange(n)
        chunk = data[at : at + rng.randint(1, max(1, n // 4))]
        to = rng.randint(0, n)
        data[to:to] = chunk
    elif op == 6:  # an interesting integer, 1/2/4/8 bytes little or big endian
        width = rng.choice((1, 2, 4, 8))
        value = rng.choice(_INTERESTING_INTS) & ((1 << (8 * width)) - 1)
        raw = value.to_bytes(width, rng.choice(("little", "big")))
        at = rng.randrange(n)
        data[at : at + width] = raw
    elif op == 7:  # splice: our prefix, the other seed's suffix
        cut = rng.randint(0, n)
        data[cut:] = other[rng.randint(0, len(other)) :] if other else b""
    else:
        spans = _tokens(bytes(data))
        token = rng.choice(_INTERESTING_TOKENS)
        if op == 8 and spans:  # replace a token
            a, b = rng.choice(spans)
            data[a:b] = token
        else:  # insert a token (or a line of the input elsewhere)
            at = rng.randint(0, n)
            data[at:at] = token + b" " if rng.random() < 0.7 else bytes(data[at : at + 80])
    return data


def mutate(rng: random.Random, seeds: list[bytes], text: bool) -> bytes:
    data = bytearray(rng.choice(seeds))
    other = rng.choice(seeds)
    for _ in range(rng.choice((1, 1, 1, 2, 2, 3, 4, 8))):
        data = mutate_once(rng, data, other, text)
    return bytes(data)


# --- runner ---------------------------------------------------------------------------------


def _alarm(_signum: int, _frame: object) -> None:
    raise Hang


def _where(e: BaseException) -> str:
    tb = traceback.extract_tb(e.__traceback__)
    if not tb:
        return "?"
    f = tb[-1]
    return f"{Path(f.filename).name}:{f.lineno} in {f.name}"


def run_one(target: Target, path: Path, data: bytes) -> tuple[str, BaseException | None, float]:
    """``("ok" | "typed" | "finding" | "hang", exception, seconds)`` for one input."""
    path.write_bytes(data)
    main = threading.current_thread() is threading.main_thread()
    if main:
        old = signal.signal(signal.SIGALRM, _alarm)
        signal.setitimer(signal.ITIMER_REAL, HANG_SECONDS)
    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            target.run(path)
        outcome, err = "ok", None
    except Hang as e:
        outcome, err = "hang", e
    except SurveyorError as e:
        outcome, err = "typed", e
    except Exception as e:
        outcome, err = "finding", e
    finally:
        if main:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, old)
    dt = time.perf_counter() - t0
    if dt > HANG_SECONDS and outcome != "finding":
        outcome = "hang"
    return outcome, err, dt


def fuzz(
    target: Target,
    workdir: Path,
    inputs: int,
    seed: int = 0,
    seconds: float | None = None,
) -> Stats:
    """Run ``inputs`` mutated inputs (or until ``seconds`` pass) through ``target``."""
    folder = workdir / target.name
    folder.mkdir(parents=True, exist_ok=True)
    seeds = target.seeds(folder / "seeds")
    if target.setup is not None:
        target.setup(folder)
    path = folder / target.filename
    rng = random.Random(f"{target.name}:{seed}")
    stats = Stats(target.name)
    t0 = time.perf_counter()
    for k in range(inputs):
        if seconds is not None and time.perf_counter() - t0 > seconds:
            break
        data = seeds[k] if k < len(seeds) else mutate(rng, seeds, target.text)
        outcome, err, _dt = run_one(target, path, data)
        stats.inputs += 1
        if outcome == "ok":
            stats.results += 1
        elif outcome == "typed":
            stats.typed_errors += 1
        else:
            _record(stats, outcome, err, data)
    stats.seconds = time.perf_counter() - t0
    return stats


def _record(stats: Stats, outcome: str, err: BaseException | None, data: bytes) -> None:
    stats.finding_inputs += 1
    if outcome == "hang":
        stats.hangs += 1
        key = ("hang", "")
        message = f"took longer than {HANG_SECONDS} s"
    else:
        assert err is not None
        key = (type(err).__name__, _where(err))
        message = " ".join(str(err).split())[:200]
    have = stats.findings.get(key)
    if have is None or len(data) < len(have.data):
        stats.findings[key] = Finding(stats.reader, key[0], key[1], message, data)


def shrink(target: Target, path: Path, finding: Finding, budget: int = 400) -> bytes:
    """A smaller input that still ends in the same (exception type, place): delta debugging."""
    data = finding.data

    def same(candidate: bytes) -> bool:
        outcome, err, _ = run_one(target, path, candidate)
        return (
            outcome == "finding"
            and err is not None
            and (type(err).__name__, _where(err))
            == (
                finding.kind,
                finding.where,
            )
        )

    step = max(1, len(data) // 2)
    while step >= 1 and budget > 0:
        at, changed = 0, False
        while at < len(data) and budget > 0:
            candidate = data[:at] + data[at + step :]
            budget -= 1
            if candidate and same(candidate):
                data, changed = candidate, True
            else:
                at += step
        if not changed:
            step //= 2
    return data
