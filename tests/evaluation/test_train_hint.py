"""The "train it with" hint of a missing agent names a command whose checkpoint evaluate finds."""

import shlex
from pathlib import Path

import pytest

from guidepipe.cli import compose
from guidepipe.evaluation.agents import _train_command
from guidepipe.stages.checkpoints import checkpoint_dir, checkpoint_for_agent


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


def test_a_missing_agent_names_its_checkpoints_on_the_same_data_with_other_settings(tmp_path, capsys):
    """Trained with train.epochs=2, evaluated without it: the note says which override is missing."""
    from algos.algos_data import write_processed_like

    from guidepipe.config import env_params
    from guidepipe.evaluation.agents import build_agents, same_data_checkpoints
    from guidepipe.stages import train
    from guidepipe.tracking import NullTracker

    common = [
        f"paths.root={tmp_path}",
        "repr=world",
        "train.batch_size=64",
        "train.progress=false",
        "model.hidden=[64]",
    ]
    trained = compose("train", [*common, "model=bc", "train.epochs=2"])
    write_processed_like(trained)
    train.run(trained, NullTracker())
    cfg = compose("evaluate", [*common, "agent.agents=[baseline,bc,afbc-256]"])
    (found,) = same_data_checkpoints(cfg, "bc")
    assert (
        found.startswith(str(train.checkpoint_dir(trained) / "best.pt")) and "train.epochs: 15 -> 2" in found
    )
    assert same_data_checkpoints(cfg, "afbc-256") == []  # no AFBC was trained
    # a checkpoint from before collect_human existed: its config names the collection's human `human`,
    # with the taut margin spelt out
    import torch

    best = train.checkpoint_dir(trained) / "best.pt"
    ckpt = torch.load(best, weights_only=False)
    old = dict(ckpt["config"])
    old["human"] = {**old.pop("collect_human"), "taut_margin": 0.5}
    torch.save({**ckpt, "config": old}, best)
    assert len(same_data_checkpoints(cfg, "bc")) == 1
    other_data = compose("evaluate", [*common, "collect.games=7"])
    assert same_data_checkpoints(other_data, "bc") == []  # trained on other data: not offered
    agents = build_agents(cfg, env_params(cfg.env, cfg.human))
    assert list(agents) == ["baseline"]
    out = capsys.readouterr().out
    assert "no checkpoint for agent 'bc'" in out and "train.epochs: 15 -> 2" in out
    assert "+agent.checkpoints.bc=PATH" in out


@pytest.mark.parametrize(("agent", "command"), [("bc+plan", "model=bc"), ("afbc-256+plan", "model=afbc")])
def test_an_agent_with_lookahead_and_no_checkpoint_names_the_train_command(tmp_path, agent, command):
    """The error asked to train 'bc+plan' and failed on that name: "'bc+plan' is not a learned agent name"."""
    from guidepipe.config import env_params
    from guidepipe.errors import GuidepipeError
    from guidepipe.evaluation.agents import build_agents

    cfg = compose("evaluate", [f"paths.root={tmp_path}", f"agent.agents=[{agent}]"])
    with pytest.raises(
        GuidepipeError, match=f"nothing to evaluate; train them first \\(e.g. guidepipe train {command}"
    ):
        build_agents(cfg, env_params(cfg.env, cfg.human))


def test_a_checkpoint_named_but_not_played_gets_a_note(tmp_path, capsys):
    """+agent.checkpoints.mine=... without mine in agent.agents used to play the defaults in silence."""
    from guidepipe.config import env_params
    from guidepipe.evaluation.agents import build_agents

    cfg = compose(
        "evaluate",
        [f"paths.root={tmp_path}", "agent.agents=[baseline]", f"+agent.checkpoints.mine={tmp_path}/x.pt"],
    )
    agents = build_agents(cfg, env_params(cfg.env, cfg.human))
    assert list(agents) == ["baseline"]
    assert (
        "agent.checkpoints names mine, which agent.agents=['baseline'] does not play; add it to play it (\"agent.agents=[baseline,mine]\")"
        in capsys.readouterr().out
    )


def test_a_model_of_recordings_trained_with_other_settings_is_named_too(tmp_path):
    """Its stored config has no paths section (the checkout's root), so reading its data address
    failed and the model was left out of the hint."""
    from algos.algos_data import write_processed_like

    from guidepipe.evaluation.agents import same_data_checkpoints
    from guidepipe.stages import train
    from guidepipe.tracking import NullTracker

    shared = Path(__file__).resolve().parents[2].parent / "shared"  # absolute: another spelling of it
    common = [
        f"paths.root={tmp_path}", "collect=import", f"paths.shared={shared}", "repr=world",
        "train.batch_size=64", "train.progress=false", "model.hidden=[16]",
    ]  # fmt: skip
    trained = compose("train", [*common, "model=bc", "train.epochs=1"])
    write_processed_like(trained)
    best = train.checkpoint_dir(trained) / "best.pt"
    train.run(trained, NullTracker())
    (found,) = same_data_checkpoints(compose("evaluate", [*common, "agent.agents=[bc]"]), "bc")
    assert found.startswith(str(best)) and "train.epochs: 15 -> 1" in found


def test_a_model_of_the_same_settings_under_another_address_is_named_as_an_earlier_versions(tmp_path, capsys):
    """Its note read "Trained on this data with other settings: PATH (); add those overrides": there
    were none to add (its features or simulator were of an earlier version)."""
    from algos.algos_data import write_processed_like

    from guidepipe.config import env_params
    from guidepipe.evaluation.agents import build_agents
    from guidepipe.stages import train
    from guidepipe.tracking import NullTracker

    common = [f"paths.root={tmp_path}", "repr=world", "train.batch_size=64", "train.progress=false"]
    trained = compose("train", [*common, "model=bc", "model.hidden=[16]", "train.epochs=1"])
    write_processed_like(trained)
    train.run(trained, NullTracker())
    folder = train.checkpoint_dir(trained)
    moved = folder.with_name(f"{folder.name.rsplit('-', 1)[0]}-0123456789ab")  # the address of older code
    folder.rename(moved)
    cfg = compose("evaluate", [*common, "model.hidden=[16]", "train.epochs=1", "agent.agents=[baseline,bc]"])
    assert list(build_agents(cfg, env_params(cfg.env, cfg.human))) == ["baseline"]
    out = capsys.readouterr().out
    assert "()" not in out and "add those overrides" not in out
    assert (
        f"by an earlier guidepipe version (older features or simulator), so not reused: {moved / 'best.pt'}"
        in out
    )


def test_a_model_trained_without_the_pull_flags_is_named_when_the_default_has_them(tmp_path, capsys):
    """Lidar's default gained the pull flags in session 22, which moved every lidar model's address:
    the note on a missing agent said only "train it with", though the user's model was one option away."""
    from algos.algos_data import write_processed_like

    from guidepipe.config import env_params
    from guidepipe.evaluation.agents import build_agents
    from guidepipe.stages import train
    from guidepipe.tracking import NullTracker

    common = [f"paths.root={tmp_path}", "train.batch_size=64", "train.progress=false", "model.hidden=[16]"]
    common += ["train.epochs=1"]
    trained = compose("train", [*common, "model=bc", "repr.pull_safety=false"])
    write_processed_like(trained)
    train.run(trained, NullTracker())
    cfg = compose("evaluate", [*common, "agent.agents=[baseline,bc]"])
    assert list(build_agents(cfg, env_params(cfg.env, cfg.human))) == ["baseline"]
    out = capsys.readouterr().out
    best = train.checkpoint_dir(trained) / "best.pt"
    assert f"A model without the pull flags (lidar's default before session 22) is trained: {best}" in out
    assert "add repr.pull_safety=false to this command" in out
    off = compose("evaluate", [*common, "agent.agents=[baseline,bc]", "repr.pull_safety=false"])
    assert list(build_agents(off, env_params(off.env, off.human))) == ["baseline", "bc"]
    assert "pull flags" not in capsys.readouterr().out
