"""One definition per setting: the command line's defaults and choices are the API's, read from
the dataclasses and registries that own them, and the vocabulary is the C++ core's."""

import dataclasses
import inspect

import pytest

from langrrt import _core
from langrrt.cli import build_parser
from langrrt.episodes.scenario import EPISODE_SPLITS
from langrrt.evaluation.explain import explain
from langrrt.evaluation.tables import EXPERIMENTS, TABLE_PLANNERS
from langrrt.language import lexicon
from langrrt.models.cnn import CNNS
from langrrt.models.frames import CNN_PRECISIONS
from langrrt.models.network import ARCHITECTURES, DEFAULT_CNN, WORD_SCENE, SceneNet
from langrrt.models.train import SceneTrainConfig
from langrrt.planning.defaults import DEFAULT_NODES, GUIDE_PATHS, PLANNERS
from langrrt.planning.plan import plan
from langrrt.shapes import COLORS, SHAPE_TABLE, SHAPES


def _args(*argv):
    return build_parser().parse_args(list(argv))


def _choices(command: str, flag: str):
    sub = next(a for a in build_parser()._actions if a.dest == "command").choices[command]
    return next(a for a in sub._actions if flag in a.option_strings).choices


def _default(function, name):
    return inspect.signature(function).parameters[name].default


def test_the_node_budget_has_one_default():
    assert DEFAULT_NODES == _core.DEFAULT_NODES == 500
    assert _default(plan, "nodes") == _default(explain, "nodes") == DEFAULT_NODES
    assert _args("plan", "--episode", "e.json").nodes == DEFAULT_NODES
    assert _args("explain", "--episode", "e.json", "--out", "x.png").nodes == DEFAULT_NODES
    assert f"nodes: typing.SupportsInt | typing.SupportsIndex = {DEFAULT_NODES}" in _core.plan.__doc__ or \
        f"nodes: int = {DEFAULT_NODES}" in _core.plan.__doc__


def test_train_takes_its_defaults_from_the_training_config():
    cfg = SceneTrainConfig()
    args = _args("train", "--data", "d", "--out", "o")
    assert cfg.lr == args.lr == 1e-3  # the shipped models' recipe
    for flag, field in (("arch", "arch"), ("cnn", "cnn"), ("cnn_precision", "cnn_precision"),
                        ("word_scene", "word_scene"), ("epochs2", "epochs_stop"), ("epochs_frames", "epochs_frames"),
                        ("epochs_recurrent", "epochs_recurrent"), ("aux_weight", "aux_weight"),
                        ("grip_weight", "grip_weight"), ("seed", "seed"), ("threads", "threads"),
                        ("minutes", "minutes"), ("batch", "batch"), ("fovea", "fovea"), ("backbone", "backbone"),
                        ("pretrain_minutes", "pretrain_minutes"), ("backbone_lr_scale", "backbone_lr_scale"),
                        ("init", "init_model"), ("ceiling", "ceiling")):
        assert getattr(args, flag) == getattr(cfg, field), flag
    assert cfg.cnn == DEFAULT_CNN == _default(SceneNet.__init__, "cnn")
    assert {f.name for f in dataclasses.fields(SceneTrainConfig)} >= {"lr", "cnn", "arch"}


@pytest.mark.parametrize("command, flag, registry", [
    ("train", "--cnn", CNNS), ("train", "--arch", ARCHITECTURES), ("train", "--word-scene", WORD_SCENE),
    ("train", "--cnn-precision", CNN_PRECISIONS), ("plan", "--planner", PLANNERS), ("plan", "--guide", GUIDE_PATHS),
    ("eval", "--experiment", EXPERIMENTS), ("maps", "--split", EPISODE_SPLITS), ("demos", "--split", EPISODE_SPLITS),
])
def test_the_command_lines_choices_are_the_registries(command, flag, registry):
    assert list(_choices(command, flag)) == list(registry)


def test_eval_runs_the_tables_planners_unless_told_and_refuses_only_unknown_ones():
    assert _args("eval", "--experiment", "concepts").planners == ",".join(TABLE_PLANNERS)
    assert set(TABLE_PLANNERS) <= set(PLANNERS) and "rrt" in PLANNERS


def test_the_vocabulary_is_the_cores():
    words = _core.vocabulary()
    assert (lexicon.VERBS, lexicon.NOUNS, lexicon.COLORS, lexicon.SIZES, lexicon.RELATIONS, lexicon.PREPOSITIONS) == (
        words["verb"], words["noun"], words["color"], words["size"], words["relation"], words["preposition"])
    assert lexicon.NOUNS == SHAPES and lexicon.COLORS == COLORS
    assert lexicon.GRASPABLE == ("block", "cup", "ball", "triangle", "quadrilateral")
    assert set(lexicon.PUSHABLE) == {n for n in SHAPES if SHAPE_TABLE[n]["pushable"]} and "cart" in lexicon.PUSHABLE
    for word in lexicon.LEXICON:  # every word the Python lexicon has, the C++ grammar accepts
        cls = lexicon.word_class(word)
        if cls == "noun":
            assert _core.check_tree(f"(approach {word})") == f"(approach {word})"


def test_eval_runs_plain_rrt_beside_the_oracle(capsys):
    """rrt is a planner wherever planners are named: eval runs it (the paper has no figure for it)."""
    import json

    from langrrt.cli import main

    assert main(["eval", "--experiment", "concepts", "--planners", "rrt,oracle", "--count", "1", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert set(res["results"]) == {"rrt", "oracle"}
    assert res["results"]["rrt"]["two"]["n"] == 1
