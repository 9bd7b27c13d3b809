"""A fast slice of the fuzz campaign (benchmarks/fuzz.py; docs/testing.md gives the full run's count)."""

import json
import subprocess
import sys
from pathlib import Path

FUZZ = Path(__file__).resolve().parents[2] / "benchmarks" / "fuzz.py"


def test_a_slice_of_the_fuzz_campaign_finds_no_crash_hang_stray_output_or_unexpected_exception():
    r = subprocess.run([sys.executable, str(FUZZ), "--count", "400", "--seed", "11", "--workers", "2", "--json"],
                       capture_output=True, text=True, timeout=600)
    res = json.loads(r.stdout)
    assert r.returncode == 0, res["findings"]
    assert res["count"] == 400 and res["crashes"] == res["hangs"] == res["exceptions"] == res["strays"] == 0


def _campaign(run):
    """A campaign whose every input is a "text" input that does `run`."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("fuzz_campaign", FUZZ)
    fuzz = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(fuzz)
    camp = fuzz.Campaign.__new__(fuzz.Campaign)
    camp.expected = (ValueError,)
    camp.case = lambda index: ("text", None)
    camp.run = lambda index: run()
    return fuzz, camp


def test_a_hang_is_told_apart_from_a_slow_machine(monkeypatch):
    import time

    def spin():
        while True:
            pass

    fuzz, camp = _campaign(spin)
    monkeypatch.setitem(fuzz.LIMIT_S, "text", 1)
    monkeypatch.setattr(fuzz, "WALL_FACTOR", 3)
    kind, what = camp.guarded(0)
    assert kind == "hang" and "text #0" in what  # a runaway loop spends CPU: caught at the CPU limit
    camp.run = lambda index: time.sleep(60)
    kind, what = camp.guarded(1)
    assert kind == "hang"  # a hang that sleeps spends none: caught at the wall-time backstop
    # An input that waits longer than its CPU limit (as on a loaded machine) but spends little CPU is not a hang.
    camp.run = lambda index: time.sleep(1.5)
    assert camp.guarded(2) is None
