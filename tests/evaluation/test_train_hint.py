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


def test_a_checkpoint_folder_stands_for_its_best_pt(tmp_path):
    from guidepipe.evaluation.agents import checkpoint_for

    folder = tmp_path / "outputs" / "checkpoints" / "mine"
    folder.mkdir(parents=True)
    cfg = compose(
        "evaluate", [f"paths.root={tmp_path}", "agent.agents=[mine]", f"+agent.checkpoints.mine={folder}"]
    )
    assert checkpoint_for(cfg, "mine") == folder / "best.pt"
    relative = compose(
        "evaluate", [f"paths.root={tmp_path}", "+agent.checkpoints.mine=outputs/checkpoints/mine"]
    )
    assert checkpoint_for(relative, "mine") == folder / "best.pt"
