"""Ctrl-C during a long native fit: KeyboardInterrupt within about a second.

A child process starts a time-delay mrDMD that fits thousands of bins
(every bin of 12 levels, delay 60; on the project's 2-core machine the
whole fit takes 12 s with the hankel engine on 20000 samples and 12 s with
the dense one on 300000, where no bin takes more than a fraction of a
second) and SIGINT is sent to it 1.5 s into the fit. The dense fit was
once 40000 samples long; when the dense engine became faster it finished
in 1.5 s on CI, before the signal, so the sizes keep a margin of about 8x. Without the binding's watcher the signal would
wait for the whole fit; with it the engine stops at its next bin."""
import os
import signal
import subprocess
import sys
import time

CHILD = r"""
import signal, sys, time
import numpy as np
import gearscope
# a process started with SIGINT ignored (a job started with `&` by a
# non-interactive shell) keeps it ignored and Python installs no
# KeyboardInterrupt handler; the test needs the interactive behaviour
signal.signal(signal.SIGINT, signal.default_int_handler)
t = np.arange({n})
y = np.sin(0.05 * t) + 0.3 * np.sin(0.31 * t) + 0.05 * np.random.default_rng(1).standard_normal(t.size)
model = gearscope.TimeDelayMrDMD(delay=60, max_level=12, engine="{engine}")
print("started", flush=True)
t0 = time.monotonic()
try:
    model.fit(y, all_bins=True, components=False)
except KeyboardInterrupt:
    print("interrupted", time.monotonic() - t0, flush=True)
    raise
print("finished", time.monotonic() - t0, flush=True)
"""


def run_and_interrupt(engine, n, after=1.5):
    proc = subprocess.Popen([sys.executable, "-c", CHILD.format(engine=engine, n=n)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "started"
        time.sleep(after)
        assert proc.poll() is None, "the fit finished before SIGINT; make it longer"
        sent = time.monotonic()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
        latency = time.monotonic() - sent
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc.returncode, out, err, latency


def test_sigint_interrupts_a_long_hankel_fit_promptly():
    code, out, err, latency = run_and_interrupt("hankel", 20_000)
    assert "finished" not in out, out
    assert "interrupted" in out, (out, err)
    assert "KeyboardInterrupt" in err, err
    assert code != 0
    assert latency < 1.5, f"exit {latency:.2f} s after SIGINT"


def test_sigint_interrupts_a_long_dense_fit_promptly():
    code, out, err, latency = run_and_interrupt("dense", 300_000)
    assert "finished" not in out, out
    assert "KeyboardInterrupt" in err, err
    assert latency < 1.5, f"exit {latency:.2f} s after SIGINT"
