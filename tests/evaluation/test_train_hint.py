"""The "train it with" hint of a missing agent names a command whose checkpoint evaluate finds."""

import shlex

import pytest

from guidepipe.cli import compose
from guidepipe.evaluation.agents import _train_command
from guidepipe.stages.train import checkpoint_dir, checkpoint_for_agent


@pytest.mark.parametrize("name", ["bc", "afbc-128", "afbc-512"])
@pytest.mark.parametrize(
    "overrides",
    [[], ["experiment=smoke", "train.epochs=1", "model.beta=3"], ["collect=import", "repr=world"]],
)
def test_the_hint_trains_the_checkpoint_evaluate_looks_for(name, overrides, tmp_path):
    cfg = compose("evaluate", [f"paths.root={tmp_path}", *overrides])
    hint = _train_command(cfg, name)
    assert hint.startswith("guidepipe train ")
    trained = compose("train", shlex.split(hint)[2:])
    assert checkpoint_dir(trained) / "best.pt" == checkpoint_for_agent(cfg, name)
