"""Bookkeeping of what a reader read and skipped, and why."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field


@dataclass
class ReadReport:
    path: str
    read: Counter[str] = field(default_factory=Counter)  # per topic
    skipped: Counter[str] = field(default_factory=Counter)  # per reason
    problems: list[str] = field(default_factory=list)  # first few one-line messages
    max_problems: int = 20

    def clear(self) -> None:
        """Forget all counts (a reader starting a new pass; callers keep the same object)."""
        self.read.clear()
        self.skipped.clear()
        self.problems.clear()

    def merge(self, other: ReadReport) -> None:
        """Add another report's counts (one log read by several readers)."""
        self.read.update(other.read)
        self.skipped.update(other.skipped)
        room = self.max_problems - len(self.problems)
        self.problems.extend(other.problems[: max(room, 0)])

    def count(self, topic: str) -> None:
        self.read[topic] += 1

    def skip(
        self, reason: str, record: int | str | None = None, detail: str = "", n: int = 1
    ) -> None:
        """Count ``n`` skipped records and keep a one-line message naming file, record, problem."""
        self.skipped[reason] += n
        if len(self.problems) < self.max_problems:
            where = self.path if record is None else f"{self.path}: record {record}"
            self.problems.append(f"{where}: {reason}" + (f" ({detail})" if detail else ""))

    def note(self, message: str) -> None:
        """A one-line message about a repair (nothing skipped), kept with the problems."""
        if len(self.problems) < self.max_problems:
            self.problems.append(f"{self.path}: {message}")

    @property
    def total_read(self) -> int:
        return sum(self.read.values())

    @property
    def total_skipped(self) -> int:
        return sum(self.skipped.values())

    def summary(self) -> str:
        parts = [f"{self.total_read} messages read"]
        if self.total_skipped:
            why = ", ".join(f"{n} {r}" for r, n in self.skipped.most_common())
            parts.append(f"{self.total_skipped} skipped ({why})")
        return f"{self.path}: " + "; ".join(parts)
