"""RepeatFilter folds repeated log messages; the first one and a later count still show."""

from __future__ import annotations

import logging

from pedipush.logs import RepeatFilter


def _record(msg: str, *args: object) -> logging.LogRecord:
    return logging.LogRecord("pedipush.x", logging.WARNING, __file__, 1, msg, args, None)


def test_repeats_are_folded_and_counted() -> None:
    now = [0.0]
    f = RepeatFilter(window_s=10.0, clock=lambda: now[0])
    assert f.filter(_record("perception: %s", "no staircase"))
    passed = []
    for k in range(5):
        now[0] = 1.0 + k
        passed.append(f.filter(_record("perception: %s", "no staircase")))
    assert passed == [False] * 5
    assert f.filter(_record("perception: %s", "other"))  # a different message is not held back
    now[0] = 12.0
    r = _record("perception: %s", "no staircase")
    assert f.filter(r)
    assert r.getMessage() == "perception: no staircase (and 5 more like it in 12 s)"
    now[0] = 30.0
    r = _record("perception: %s", "no staircase")
    assert f.filter(r) and r.getMessage() == "perception: no staircase"  # nothing was held back since
