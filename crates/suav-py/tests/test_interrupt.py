"""Ctrl-C during a long solve: SIGINT sent to a Python process solving on the paper grid stops
the solve with KeyboardInterrupt, and the process goes on (another solve runs)."""

import os
import signal
import subprocess
import sys

from conftest import SMALL

CHILD = r"""
import signal
import sys
import suav

# Python installs its Ctrl-C handler only where SIGINT was not ignored when it started, and a
# background job of a shell without job control (`cmd &` in a script, as CI runners may
# start the tests) ignores it: restore it, so the test does not depend on how it was started.
signal.signal(signal.SIGINT, signal.default_int_handler)

def progress(it, res, sec):
    if it == 1:
        print("solving", flush=True)

cfg = suav.Config.paper()
try:
    # The reference sweeps at delta 0.999 take minutes: only Ctrl-C ends this solve.
    suav.solve(cfg, delta=0.999, epsilon=1e-12, method="reference", progress=progress)
    print("finished", flush=True)
except KeyboardInterrupt:
    print("interrupted", flush=True)
s = suav.solve(suav.Config.from_toml(sys.argv[1]))
print("after", s.report["converged"], flush=True)
"""


def test_sigint_stops_a_solve_cleanly():
    p = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(SMALL)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert p.stdout.readline().strip() == "solving"
        os.kill(p.pid, signal.SIGINT)
        # A hang guard only (not a timing assertion): the child must end by itself.
        out, err = p.communicate(timeout=300)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 0, err
    assert out.split() == ["interrupted", "after", "True"], (out, err)
