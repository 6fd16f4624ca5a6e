"""The fake Spot's low-priority render thread and the stream gap histograms."""

from __future__ import annotations

import os
import sys
import threading

import pytest

from drivers.spot.joint_stream import GAP_BUCKETS_MS, gap_bucket, gap_histogram
from sim_backend.fake_spot.control_server import receive_gap_histogram
from sim_backend.fake_spot.render_thread import RENDER_NICE, RenderThread, renice_threads


def test_render_thread_runs_calls_in_order_and_reraises() -> None:
    r = RenderThread()
    try:
        names = [r.call(lambda: threading.current_thread().name) for _ in range(3)]
        assert names == ["fake-spot-render"] * 3
        with pytest.raises(ZeroDivisionError):
            r.call(lambda: 1 / 0)
        assert r.call(lambda: 7) == 7  # still serving after a failed call
    finally:
        r.stop()


@pytest.mark.skipif(sys.platform != "linux", reason="per-thread nice is Linux only")
def test_render_thread_and_its_helpers_run_at_lower_priority() -> None:
    r = RenderThread()
    seen: dict[str, int] = {}

    def spawn_helper() -> int:  # a pool thread the renderer starts inherits its priority
        def work() -> None:
            seen["helper"] = os.getpriority(os.PRIO_PROCESS, threading.get_native_id())

        th = threading.Thread(target=work, name="zed-rays_test")
        th.start()
        th.join()
        return os.getpriority(os.PRIO_PROCESS, threading.get_native_id())

    try:
        own = os.getpriority(os.PRIO_PROCESS, threading.get_native_id())
        assert r.call(spawn_helper) >= max(own, RENDER_NICE)
        assert seen["helper"] >= RENDER_NICE
        assert os.getpriority(os.PRIO_PROCESS, threading.get_native_id()) == own  # caller untouched
    finally:
        r.stop()


@pytest.mark.skipif(sys.platform != "linux", reason="per-thread nice is Linux only")
def test_renice_threads_lowers_only_matching_threads() -> None:
    go, done = threading.Event(), threading.Event()
    prio: dict[str, int] = {}

    def body(name: str) -> None:
        go.wait(5.0)
        prio[name] = os.getpriority(os.PRIO_PROCESS, threading.get_native_id())
        done.wait(5.0)

    # a prefix of its own: other tests may leave the camera's "zed-rays" pool threads alive
    ths = [threading.Thread(target=body, args=(n,), name=n) for n in ("renice-test-rays_9", "other-9")]
    for th in ths:
        th.start()
    try:
        assert renice_threads(("renice-test-rays",), RENDER_NICE) == 1
        go.set()
    finally:
        done.set()
        for th in ths:
            th.join()
    assert prio["renice-test-rays_9"] >= RENDER_NICE and prio["other-9"] < RENDER_NICE


def test_gap_histograms_bucket_at_the_edges() -> None:
    assert gap_bucket(0.005) == 0 and gap_bucket(0.0051) == 1 and gap_bucket(0.5) == len(GAP_BUCKETS_MS)
    counts = [0] * (len(GAP_BUCKETS_MS) + 1)
    for g in (0.001, 0.015, 0.015, 0.3):
        counts[gap_bucket(g)] += 1
    h = gap_histogram(counts)
    assert h["<=5ms"] == 1 and h["<=20ms"] == 2 and h[">200ms"] == 1 and sum(h.values()) == 4
    # the fake's receive gaps: same buckets; a pause between two activations is not a gap
    fake = receive_gap_histogram([0.0, 0.001, 0.016, 0.031, 0.331, 10.0])
    assert fake["<=5ms"] == 1 and fake["<=20ms"] == 2 and fake[">200ms"] == 1 and sum(fake.values()) == 4
