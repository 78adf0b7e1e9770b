"""Ctrl-C stops a long call: KeyboardInterrupt within a fraction of a second, not after the
solve."""

import os
import signal
import subprocess
import sys
import time

SCRIPT = r"""
import sys, time
sys.path.insert(0, sys.argv[1])
from conftest import torus
import lbssd
V, F = torus(400, 150)
print("start", flush=True)
t = time.perf_counter()
try:
    lbssd.spectrum(V, F, k=300, threads=1)
    print("finished", flush=True)
except KeyboardInterrupt:
    print(f"interrupted after {time.perf_counter() - t:.2f} s", flush=True)
    # The flag is cleared: the next call works.
    e, _ = lbssd.spectrum(V[:2000], F[(F < 2000).all(1)], k=5, threads=1)
    print("again", len(e), flush=True)
"""


def test_ctrl_c_interrupts_a_spectrum_and_the_next_call_works():
    p = subprocess.Popen(
        [sys.executable, "-c", SCRIPT, os.path.dirname(__file__)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    assert p.stdout.readline().strip() == "start"
    time.sleep(1.0)
    t = time.perf_counter()
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=60)
    assert "interrupted after" in out, out + err
    assert time.perf_counter() - t < 5
    assert "again 5" in out, out + err
