"""Zenoh key-expression matching, for the in-memory bus and for checks on expressions."""

from __future__ import annotations


def key_matches(key_expr: str, key: str) -> bool:
    """Zenoh key-expression matching: ``*`` is one chunk, ``**`` is any number of chunks."""
    pattern, chunks = key_expr.split("/"), key.split("/")

    def match(i: int, j: int) -> bool:
        if i == len(pattern):
            return j == len(chunks)
        if pattern[i] == "**":
            return any(match(i + 1, k) for k in range(j, len(chunks) + 1))
        if j == len(chunks):
            return False
        return (pattern[i] == "*" or pattern[i] == chunks[j]) and match(i + 1, j + 1)

    return match(0, 0)
