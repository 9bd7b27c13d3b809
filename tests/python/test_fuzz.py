"""A fast slice of the fuzz campaign (benchmarks/fuzz.py; the README gives the full run's count)."""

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
