"""`langrrt explain`: the attention-map figure."""

import json
import subprocess
import sys

import numpy as np
import torch
from PIL import Image

from langrrt.evaluation.explain import tree_layout
from langrrt.language import parse
from langrrt.models.basics import Plan
from langrrt.models.network import SceneNet


def test_the_layout_puts_the_root_on_top_and_each_word_over_what_it_modifies():
    plan = Plan.of(parse("grab the orange ball below the black triangle").tree)
    lay = dict(zip((k.split("/")[0] for k in plan.keys), tree_layout(plan)))
    assert lay["grab"][1] == 0 and lay["below"][1] == 1
    assert lay["orange"][1] == lay["black"][1] == 2 and lay["ball"][1] == lay["triangle"][1] == 3
    assert lay["ball"][0] < lay["triangle"][0] and lay["orange"][0] == lay["ball"][0]
    assert lay["below"][0] == (lay["orange"][0] + lay["black"][0]) / 2


def test_explain_draws_one_panel_per_word_at_the_start_and_the_returned_node(tmp_path):
    model = tmp_path / "model"
    model.mkdir()
    torch.manual_seed(0)
    net = SceneNet()
    with torch.no_grad():
        net.head.linear.bias[9] = -6.0  # a stop probability that never passes: the start is not returned
    torch.save({"arch": "compositional", "view": "scene", "model": net.state_dict()}, model / "model.pt")
    eps = tmp_path / "eps"
    r = subprocess.run([sys.executable, "-m", "langrrt", "maps", "--split", "test-2", "--count", "1", "--seed", "77",
                        "--out", str(eps), "--quiet"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    ep = next(eps.glob("*.json"))
    png = tmp_path / "x.png"
    r = subprocess.run([sys.executable, "-m", "langrrt", "explain", "--episode", str(ep), "--model", str(model),
                        "--out", str(png), "--nodes", "60", "--json"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stderr.startswith("explain: planning with") and "then the figure" in r.stderr  # it says what it does
    drawn = json.loads(r.stdout)
    words = Plan.of(parse(json.loads(ep.read_text())["command"]).tree).words
    assert drawn["steps"] > 0 and drawn["panels"] == 3 + 2 * words and drawn["nodes"] == 60
    img = np.asarray(Image.open(png))
    assert img.shape[:2] == (drawn["height"], drawn["width"]) and img.std() > 10
    # An egocentric model has no scene-view maps to draw: a clear error, nothing written.
    bad = tmp_path / "none.png"
    r = subprocess.run([sys.executable, "-m", "langrrt", "explain", "--episode", str(ep), "--model", str(tmp_path),
                        "--out", str(bad)], capture_output=True, text=True)
    assert r.returncode == 2 and "model" in r.stderr and not bad.exists()
