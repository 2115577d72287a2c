"""Signals sent to a running flight at an event of the run, not after a wait on the clock."""

from __future__ import annotations

import re
import subprocess


def signal_at(proc: subprocess.Popen, sim_s: float, signum: int) -> bytes:
    """Send ``signum`` once a ``-v`` run's log says it planned the step at ``sim_s`` (an event
    in the run, not a wait on the clock); the rest of its stderr."""
    seen = b""
    for line in proc.stderr:                     # type: ignore[union-attr]
        seen += line
        m = re.search(rb" t=(\d+) s ", line)
        if m and int(m.group(1)) >= sim_s:
            proc.send_signal(signum)
            break
    _, err = proc.communicate(timeout=60)
    return seen + err
