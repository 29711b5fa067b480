"""Ctrl-C: an interrupted run() or trials() raises KeyboardInterrupt soon and writes nothing; the
GIL is released while a batch runs."""

import os
import signal
import subprocess
import sys
import textwrap
import threading
import time

import pytest

import losloc

BIG = 10_000_000  # hours of trials: only an interrupt ends these batches within the test


def interrupt_after(seconds):
    timer = threading.Timer(seconds, os.kill, (os.getpid(), signal.SIGINT))
    timer.start()
    return timer


@pytest.mark.parametrize("batch", ["run", "trials"])
def test_sigint_from_a_thread_stops_the_batch(tmp_path, batch):
    out = tmp_path / "summary.json"
    timer = interrupt_after(1.0)
    started = time.monotonic()
    try:
        with pytest.raises(KeyboardInterrupt):
            if batch == "run":
                losloc.run(trials=BIG, threads=2, output=out)
            else:
                losloc.trials(trials=BIG, threads=2)
    finally:
        timer.cancel()
    elapsed = time.monotonic() - started
    assert elapsed < 30.0, f"stopped {elapsed:.1f} s after starting"
    assert list(tmp_path.iterdir()) == [], "an interrupted run leaves no file, temporary or not"


def test_sigint_from_another_process_stops_a_script(tmp_path):
    out = tmp_path / "summary.json"
    script = textwrap.dedent(
        f"""
        import sys, losloc
        print("started", flush=True)
        try:
            losloc.run(trials={BIG}, threads=2, output={str(out)!r})
        except KeyboardInterrupt:
            print("interrupted", flush=True)
            sys.exit(130)
        """
    )
    child = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == "started"
        time.sleep(1.0)
        child.send_signal(signal.SIGINT)
        rc = child.wait(timeout=60)
    finally:
        if child.poll() is None:
            child.kill()
    assert child.stdout.read().strip() == "interrupted"
    assert rc == 130
    assert list(tmp_path.iterdir()) == []


def test_the_gil_is_released_while_a_batch_runs():
    done = threading.Event()
    result = {}

    def work():
        result["summary"] = losloc.run(trials=50000, threads=1)
        done.set()

    t = threading.Thread(target=work)
    started = time.monotonic()
    t.start()
    ticks = 0
    while not done.is_set():
        ticks += 1
        time.sleep(0.001)
    elapsed = time.monotonic() - started
    t.join()
    assert result["summary"]["trials"] == 50000
    # The batch takes about half a second here (tenths of a second on any machine); a held GIL
    # would stop this thread for all of it, leaving it one or two ticks. Free, it ticks about once
    # a millisecond: demand a twentieth of that.
    assert elapsed > 0.05, f"the batch took only {elapsed:.3f} s: too short to tell"
    assert ticks > 0.05 * elapsed * 1000, f"{ticks} ticks in {elapsed:.3f} s"
