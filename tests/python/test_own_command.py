"""A sentence of one's own, planned on an episode's map (langrrt plan/explain/judge --command,
langrrt.plan(command=)), and an episode whose command and tree disagree never planned by the
stale tree: what a plan prints names the command and the tree it planned."""

import json

import pytest
from conftest import obj, room

import langrrt
from langrrt.cli import main

#: A red block and a blue ball; the robot at (1, 2).
MAP = room(obj(0, "block", 2.6, 1.0, size="big", color="red"), obj(1, "ball", 2.2, 3.0, color="blue"))


def write(tmp_path, **fields):
    path = tmp_path / "ep.json"
    path.write_text(json.dumps({"version": 1, "map": MAP, **fields}))
    return path


def run(capsys, *args):
    code = main(list(map(str, args)))
    out, err = capsys.readouterr()
    return code, out, err


def test_plan_command_plans_that_sentence_on_the_episodes_map_not_the_files_command(tmp_path, capsys):
    ep = write(tmp_path, command="push the red block", tree="(push (red block))")
    code, out, err = run(capsys, "plan", "--episode", ep, "--command", "go to the blue ball", "--nodes", 300, "--json",
                         "--out", tmp_path / "r.json")
    assert code == 0, err
    r = json.loads(out)
    assert r == json.loads((tmp_path / "r.json").read_text())
    assert r["command"] == "go to the blue ball" and r["tree"] == "(approach (blue ball))"
    assert [s["from"] for s in r["substitutions"]] == ["go to"] and r["substitutions"][0]["to"] == "approach"
    assert r["success"] is True  # the sentence's verdict: the robot ends near the blue ball ...
    world = langrrt.World(MAP)
    states = [world.state_from_json(s) for s in r["states"]]
    assert langrrt.Oracle(world, "(approach (blue ball))").judge(states)["satisfied"]
    assert not langrrt.Oracle(world, "(push (red block))").judge(states)["satisfied"]  # ... not the file's command
    code, out, err = run(capsys, "plan", "--episode", ep, "--command", "go to the blue ball", "--nodes", 300)
    lines = out.splitlines()
    assert code == 0 and lines[:2] == ["command: go to the blue ball → (approach (blue ball))",
                                       "substitution: go to → approach (WordNet travel.v.01, 1.00)"], out
    assert lines[2].startswith("oracle: satisfied; 300 nodes in ")
    # judge reads the same sentence
    code, out, _ = run(capsys, "judge", "--episode", ep, "--states", tmp_path / "r.json", "--command", "go to the blue ball")
    assert code == 0 and out.startswith("satisfied")
    code, out, _ = run(capsys, "judge", "--episode", ep, "--states", tmp_path / "r.json")
    assert code == 0 and out.startswith("not satisfied")


def test_the_python_api_plans_a_command_and_says_what_it_planned():
    ep = {"command": "push the red block", "tree": "(push (red block))", "map": MAP}
    r = langrrt.plan(ep, "oracle", nodes=300, command="approach the blue ball")
    assert (r.command, r.command_tree, r.substitutions, r.success) == ("approach the blue ball", "(approach (blue ball))",
                                                                       [], True)
    r = langrrt.plan(ep, "oracle", nodes=30)
    assert (r.command, r.command_tree) == ("push the red block", "(push (red block))")
    with pytest.raises(langrrt.InputError, match="command: unknown word 'moon'"):
        langrrt.plan(ep, "oracle", command="fly to the moon")


@pytest.mark.parametrize("command", [
    ["plan", "--planner", "oracle", "--out", "{out}"], ["plan", "--planner", "ours"], ["judge", "--states", "{out}"],
    ["render", "--out", "{out}"], ["explain", "--out", "{out}"],
])
def test_an_episode_whose_command_and_tree_disagree_is_refused_naming_both(command, tmp_path, capsys):
    """The file's command was edited, its tree not: planning (judging, drawing) the old tree would
    report a wrong answer as right."""
    ep = write(tmp_path, command="go to the blue ball", tree="(carry (red block))")
    out = tmp_path / "x.out"
    code, stdout, err = run(capsys, command[0], "--episode", ep, *[a.format(out=out) for a in command[1:]])
    assert code == 2 and stdout == "" and err.count("\n") == 1, err
    assert "'go to the blue ball' parses to (approach (blue ball)), the tree is (carry (red block))" in err
    assert err.startswith(f"error: {ep}: command and tree disagree")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ep.json"]  # nothing written
    with pytest.raises(langrrt.InputError, match="command and tree disagree"):
        langrrt.plan(json.loads(ep.read_text()), "oracle")


def test_an_episode_with_a_command_and_no_tree_is_parsed_not_refused(tmp_path, capsys):
    ep = write(tmp_path, command="approach the blue ball")
    code, out, err = run(capsys, "plan", "--episode", ep, "--planner", "ours", "--nodes", 50)
    assert code == 0, err
    assert out.splitlines()[0] == "command: approach the blue ball → (approach (blue ball))"
    assert out.splitlines()[1].startswith("ours: ")
    # Spacing alone is no disagreement; a tree with no command is planned as it is, and says so.
    assert run(capsys, "plan", "--episode", write(tmp_path, command="approach the blue ball",
                                                   tree="( approach  (blue ball))"), "--nodes", 20)[0] == 0
    code, out, _ = run(capsys, "plan", "--episode", write(tmp_path, tree="(approach (blue ball))"), "--nodes", 20)
    assert code == 0 and out.splitlines()[0] == "tree: (approach (blue ball)) (the episode's, with no command)"


@pytest.mark.parametrize("args, message", [
    (["plan", "--command", "fly to the moon"], "error: --command: unknown word 'moon'"),
    (["plan", "--command", ""], "error: --command: nothing to parse"),
    (["explain", "--command", "grab", "--out", "{out}"], "error: --command: cannot parse 'grab'"),
    (["judge", "--states", "{out}", "--command", "the"], "error: --command:"),
])
def test_a_command_that_does_not_parse_is_one_line_naming_it(args, message, tmp_path, capsys):
    ep = write(tmp_path, command="push the red block", tree="(push (red block))")
    out = tmp_path / "x.png"
    code, stdout, err = run(capsys, args[0], "--episode", ep, *[a.format(out=out) for a in args[1:]])
    assert code == 2 and stdout == "" and err.startswith(message) and err.count("\n") == 1, err
    assert not out.exists()


def test_an_episode_with_no_command_names_the_way_to_give_one(tmp_path, capsys):
    code, _, err = run(capsys, "plan", "--episode", write(tmp_path), "--planner", "oracle")
    assert code == 2 and "needs an episode with a command, or --command TEXT" in err
    code, out, _ = run(capsys, "plan", "--episode", write(tmp_path), "--planner", "oracle", "--command",
                       "touch the red block", "--nodes", 20)
    assert code == 0 and out.startswith("command: touch the red block → (touch (red block))\noracle: ")


def test_langrrt_plan_plans_a_tree_given_to_it_and_prints_the_tree_it_planned(tmp_path, capsys):
    """langrrt-plan parses no English: --tree takes what langrrt parse prints, and what it prints
    (as text and JSON) names the tree planned, as langrrt plan does."""
    import subprocess
    import sys
    from pathlib import Path

    exe = Path(sys.executable).with_name("langrrt-plan")
    ep = write(tmp_path, command="push the red block", tree="(push (red block))")
    assert main(["parse", "approach the blue ball"]) == 0
    tree = capsys.readouterr().out.splitlines()[0]

    def plan(*args):
        return subprocess.run([str(exe), "--episode", str(ep), "--planner", "oracle", "--nodes", "300", *map(str, args)],
                              capture_output=True, text=True, timeout=120)

    r = plan("--tree", tree, "--json")
    assert r.returncode == 0, r.stderr
    got = json.loads(r.stdout)
    assert (got["tree"], got["command"], got["success"]) == ("(approach (blue ball))", None, True)
    code = main(["plan", "--episode", str(ep), "--command", "approach the blue ball", "--nodes", "300", "--json"])
    want = json.loads(capsys.readouterr().out)
    assert code == 0 and (want["path"], want["tree"]) == (got["path"], got["tree"])  # the same plan
    lines = plan().stdout.splitlines()
    assert lines[0] == "command: push the red block → (push (red block))" and lines[1].startswith("oracle: ")
    assert plan("--tree", tree).stdout.splitlines()[0] == "tree: (approach (blue ball)) (given by --tree)"
    r = plan("--tree", "(approach (blue moon))")
    assert r.returncode == 2 and r.stderr.startswith("error: --tree: ") and "moon" in r.stderr
    r = plan("--out", tmp_path / "no" / "r.json")
    assert r.returncode == 2 and r.stdout == "" and not (tmp_path / "no").exists()
    assert r.stderr == f"error: --out: {tmp_path}/no/r.json: {tmp_path}/no: no such folder (make it first)\n"
    help_text = subprocess.run([str(exe), "--help"], capture_output=True, text=True).stdout
    assert "--tree T" in help_text and "langrrt parse" in help_text and "langrrt plan --command" in help_text
