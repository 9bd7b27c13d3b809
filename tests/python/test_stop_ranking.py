"""benchmarks/stop_ranking.py: what the stop follows in a tree, and where a missed tree's returned node stands."""

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_each_verb_reports_its_missed_trees_consistently():
    r = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "stop_ranking.py"), "--split", "test-2", "--seed",
                        "5001", "--count", "8", "--nodes", "80"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    per_verb = json.loads(r.stdout)["per_verb"]
    assert per_verb  # (here one of these 8 trees is missed, a leave; a learned tree is not pinned to a CPU's bits)
    for verb, v in per_verb.items():
        # Figures over the missed trees exist exactly where there are some.
        none = [v[k] is None for k in ("missed_dist", "missed_nearest_is_patient", "missed_map_on_patient")]
        assert none == [v["missed"] == 0] * 3, verb
        if v["missed"]:
            assert 0.0 <= v["missed_nearest_is_patient"] <= 1.0 and v["missed_dist"] >= 0 and v["done_dist"] >= 0
            assert 0.0 <= v["missed_map_on_patient"] <= 1.0
