"""Out-of-range config values are refused at compose, before any work (guidepipe/validation.py)."""

import re
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from omegaconf import OmegaConf

from guidepipe.algos.device import pick_device
from guidepipe.cli import compose
from guidepipe.errors import ConfigError, GuidepipeError
from guidepipe.stages import STAGES
from guidepipe.validation import RULES

CONF = Path(__file__).resolve().parents[1] / "conf"
SKIP_GROUPS = {"hydra"}  # launcher configs compose only with their plugin (tests/test_tracking.py)


def _options():
    """Every group option in conf/, experiments included; env files also as collect_env."""
    for group in sorted(p for p in CONF.iterdir() if p.is_dir() and p.name not in SKIP_GROUPS):
        for yaml in sorted(group.glob("*.yaml")):
            yield f"{group.name}={yaml.stem}"
            if group.name == "env":
                yield f"env@collect_env={yaml.stem}"


@pytest.mark.parametrize("stage", STAGES)
def test_defaults_pass(stage):
    assert compose(stage, []).stage == stage


@pytest.mark.parametrize("override", list(_options()))
def test_every_conf_option_passes(override):
    compose("all", [override])


def test_every_experiment_is_checked():
    assert {o for o in _options() if o.startswith("experiment=")} >= {
        "experiment=smoke",
        "experiment=recordings",
    }


def test_every_rule_names_a_key_of_the_schema():
    cfg = compose("collect", [])
    absent = object()
    for rule in RULES:  # a typo in the table would silently check nothing (a key may hold null)
        assert OmegaConf.select(cfg, rule.key.replace("[]", ".0"), default=absent) is not absent, rule.key


BAD = [
    ("seed=-3", "seed=-3"),
    ("collect.seed=-1", "collect.seed=-1"),
    ("collect.max_steps=0", "collect.max_steps=0"),
    ("collect.games=0", "collect.games=0"),
    ("collect.obstacle_counts=[-1]", "collect.obstacle_counts=[-1]"),
    ("collect.obstacle_counts=[0,-2]", "collect.obstacle_counts=[0,-2]"),
    ("collect.skills.1.pause_prob=1.5", "collect.skills[1].pause_prob=1.5"),
    ("collect.skills.0.weight=-1", "collect.skills[0].weight=-1"),
    ("collect.skills.2.wrong_move_prob=-0.1", "collect.skills[2].wrong_move_prob=-0.1"),
    ("collect.skills.0.pause_len=-1", "collect.skills[0].pause_len=-1"),
    ("collect.skills.0.clearance=-1", "collect.skills[0].clearance"),
    ("collect.skills.0.carrot_ahead=-1", "collect.skills[0].carrot_ahead"),
    ("collect.skills=[]", "collect.skills=[]"),
    ("collect.source=scraped", "collect.source=scraped"),
    ("env.leash=-5", "env.leash=-5"),
    ("env.max_steps=0", "env.max_steps=0"),
    ("env.width=0", "env.width=0"),
    ("env.gamma=1.5", "env.gamma=1.5"),
    ("env.gamma=0", "env.gamma=0"),
    ("env.obstacle_min=0", "env.obstacle_min=0"),
    ("env.obstacle_min=200", "env.obstacle_max=100"),
    ("env.n_obstacles=-1", "env.n_obstacles=-1"),
    ("env.wall_margin=-1", "env.wall_margin"),
    ("collect_env.step_size=0", "collect_env.step_size=0"),
    ("collect_env.goal_radius=-1", "collect_env.goal_radius"),
    ("human.epsilon=1.2", "human.epsilon=1.2"),
    ("human.hesitate=-0.1", "human.hesitate=-0.1"),
    ("human.pull_away=2", "human.pull_away"),
    ("human.follow_steps=-1", "human.follow_steps=-1"),
    ("human.taut_margin=-1", "human.taut_margin"),
    ("collect_human.epsilon=1.2", "collect_human.epsilon=1.2"),
    ("collect_human.taut_margin=-1", "collect_human.taut_margin"),
    ("human.taut_margin=50", "shorter than env.leash (50.0)"),  # taut at any distance; 150: never
    ("collect_human.taut_margin=120", "shorter than collect_env.leash (50.0)"),
    ("agent.agents=[]", "agent.agents=[]"),  # evaluate failed with an IndexError traceback
    ("agent.agents=[bc,bc]", "a list without repeats"),
    ("pipeline.reprs=[world,world]", "a list without repeats"),  # the comparison had each row twice
    ("pipeline.models=[bc,bc]", "a list without repeats"),
    ("agent.temperature=0", "agent.temperature=0"),
    ("agent.plan.search=astar", "agent.plan.search=astar"),
    ("agent.plan.hold=-1", "agent.plan.hold=-1"),
    ("agent.plan.margin=-2", "agent.plan.margin=-2"),
    ("agent.plan.stall=-5", "agent.plan.stall=-5"),
    ("agent.plan.stall_progress=-1", "agent.plan.stall_progress=-1"),
    ("preprocess.val_fraction=0", "preprocess.val_fraction=0"),
    ("preprocess.val_fraction=1", "preprocess.val_fraction=1"),
    ("preprocess.seed=-1", "preprocess.seed=-1"),
    ("repr.name=foo", "repr.name=foo"),
    ("repr.n_rays=-1", "repr.n_rays=-1"),
    ("repr.max_range=0", "repr.max_range=0"),
    ("repr.pixel_width=0", "repr.pixel_width=0"),
    ("repr.pixel_height=-3", "repr.pixel_height=-3"),
    ("repr.max_obstacles=-1", "repr.max_obstacles=-1"),
    ("repr.history=-2", "repr.history=-2"),
    ("model.name=foo", "model.name=foo"),
    ("model.hidden=[]", "model.hidden=[]"),
    ("model.hidden=[64,0]", "model.hidden=[64,0]"),
    ("model.critic_width=-8", "model.critic_width=-8"),
    ("model.filter=soft", "model.filter=soft"),
    ("model.beta=-1", "model.beta"),
    ("model.w_max=0", "model.w_max=0"),
    ("model.target_update=0", "model.target_update=0"),
    ("model.target_update=1.5", "model.target_update=1.5"),
    ("model.critic_lr=0", "model.critic_lr=0"),
    ("train.epochs=0", "train.epochs=0"),
    ("train.batch_size=0", "train.batch_size=0"),
    ("train.lr=-1", "train.lr=-1"),
    ("train.lr=inf", "train.lr=inf"),
    ("train.keyframe_weight=-1", "train.keyframe_weight=-1"),
    ("train.ema=1", "train.ema=1"),
    ("train.weight_decay=-0.1", "train.weight_decay"),
    ("train.patience=-1", "train.patience=-1"),
    ("train.seed=-1", "train.seed=-1"),
    ("train.threads=-2", "train.threads=-2"),
    ("train.max_updates_per_epoch=-1", "train.max_updates_per_epoch=-1"),
    ("train.device=foo", "train.device=foo"),
    ("train.device=cuda:x", "train.device=cuda:x"),
    ("model.name=bc", "model.filter=exp"),  # the afbc section renamed: it would still train AFBC
    ("pipeline.models=[afbc]", "pipeline.models=[afbc]"),
    ("pipeline.models=[]", "pipeline.models=[]"),
    ("pipeline.evaluate_agents=[baselin]", "pipeline.evaluate_agents=[baselin]"),
    ("pipeline.reprs=[foo]", "pipeline.reprs=[foo]"),
    ("pipeline.reprs=[pixel,lidar]", "pipeline.reprs=[pixel,lidar]"),  # lidar's route hint is on
    ("evaluate.games=0", "evaluate.games=0"),
    ("evaluate.suites=[]", "evaluate.suites=[]"),
    ("evaluate.suites=[-1]", "evaluate.suites=[-1]"),
    ("evaluate.seed=-1", "evaluate.seed=-1"),
    ("evaluate.gifs=-1", "evaluate.gifs=-1"),
    ("collect.name=''", "collect.name="),  # wrote the dataset's files straight into data/raw
    ("collect.name=../../escape", "collect.name=../../escape"),  # wrote outside data/
    ("collect.name=a/b", "collect.name=a/b"),
    ("collect.name=..", "collect.name=.."),
    ("collect.skills=[{name:a,weight:0.0}]", "weights add up to more than 0"),  # crashed in the guide
    ("evaluate.suites=[0,0]", "evaluate.suites=[0,0]"),  # two identical rows in results.csv
    ("collect_env.step_size=100", "shorter than collect_env.leash"),
    # NaN weights: collect played every game, then blamed the file it wrote; evaluate wrote Infinity
    ("collect_env.rewards.goal=nan", "collect_env.rewards.goal=nan"),
    ("env.rewards.step=inf", "env.rewards.step=inf"),
    ("env.rewards.human_collision=-inf", "env.rewards.human_collision=-inf"),
]

EVALUATE_BAD = [
    ("agent.agents=[baseline,foo]", "not foo"),  # refused only after MLflow was set up (exit 1)
    ("agent.agents=[afbc-0]", "not afbc-0"),  # its note suggested model.critic_width=0
    ("agent.agents=[oracle+plan]", "not oracle+plan"),
    ("+agent.checkpoints.baseline=x.pt", "built-in names"),  # the checkpoint never played, silently
]


@pytest.mark.parametrize(("override", "named"), EVALUATE_BAD, ids=[b[0] for b in EVALUATE_BAD])
def test_agents_evaluate_cannot_play_are_refused_where_they_are_played(override, named):
    with pytest.raises(ConfigError, match=re.escape(named)):
        compose("evaluate", [override])
    compose("all", [override])  # all plays pipeline.models and pipeline.evaluate_agents, not agent.agents


@pytest.mark.parametrize(("override", "named"), BAD, ids=[b[0] for b in BAD])
def test_out_of_range_values_are_refused(override, named):
    with pytest.raises(ConfigError) as err:
        compose("train", [override])
    message = str(err.value)
    assert named in message and "it must be" in message
    assert "\n" not in message  # one paragraph
    assert "guidepipe train --help" in message


@pytest.mark.parametrize(
    ("override", "named", "hint"),
    [("+train.epoch=3", "train.epoch", "train.epochs"), ("+seedx=1", "seedx", "seed")],
)
def test_keys_no_stage_reads_are_refused_with_the_nearest_real_key(override, named, hint):
    with pytest.raises(ConfigError) as err:
        compose("train", [override])
    message = str(err.value)
    assert f"{named} (did you mean {hint}?)" in message and "no stage reads" in message
    assert "\n" not in message


@pytest.mark.parametrize(
    ("overrides", "named"),
    [
        (["repr=pixel", "repr.pixel_width=16"], "repr.pixel_width=16"),  # preprocess passed, train crashed
        (["repr=pixel", "repr.pixel_height=1"], "repr.pixel_height=1"),
        (
            ["pipeline.reprs=[pixel]", "repr.route=false", "repr.pull_safety=false", "repr.pixel_width=10"],
            "repr.pixel_width=10",
        ),
        (["repr=pixel", "repr.route=true"], "repr.route=True"),  # refused at run time before, exit 1
        (["repr=pixel", "repr.pull_safety=true"], "repr.pull_safety=True"),
        (["repr=pixel", "repr.history=2"], "repr.history=2"),
        (["repr=pixel", "repr.human_clearance=true"], "repr.human_clearance=True"),
    ],
)
def test_pixel_settings_no_network_can_train_are_refused(overrides, named):
    with pytest.raises(ConfigError, match=re.escape(named)):
        compose("train", overrides)
    compose(
        "train", ["repr=pixel", "repr.pixel_width=17", "repr.pixel_height=17"]
    )  # the smallest that trains
    compose("train", ["repr=lidar", "repr.pixel_width=4"])  # no pixels made: the key plays no part
    for stage in ("collect", "evaluate"):  # neither makes features from the repr section
        compose(stage, overrides)


def test_the_smallest_pixel_size_allowed_trains():
    import torch

    from guidepipe.algos.networks import make_policy
    from guidepipe.validation import PIXEL_MIN

    net = make_policy((3, PIXEL_MIN, PIXEL_MIN), [8])
    assert net(torch.zeros(2, 3, PIXEL_MIN, PIXEL_MIN, dtype=torch.uint8)).shape == (2, 5)
    with pytest.raises(RuntimeError):
        make_policy((3, PIXEL_MIN - 1, PIXEL_MIN), [8])


def test_plus_still_names_checkpoints():
    cfg = compose("evaluate", ["agent.agents=[mine]", "+agent.checkpoints.mine=path/best.pt"])
    assert cfg.agent.checkpoints.mine == "path/best.pt"


def test_comparison_names_the_representations_the_package_has():
    from guidepipe.representations import NAMES
    from guidepipe.validation import REPRS

    assert REPRS == NAMES
    cfg = compose("all", ["pipeline.reprs=[pixel]", "repr.route=false", "repr.pull_safety=false"])
    assert list(cfg.pipeline.reprs) == ["pixel"]


def test_obstacle_bounds_must_leave_a_whole_side():
    with pytest.raises(ConfigError) as err:
        compose("train", ["env.obstacle_min=30.2", "env.obstacle_max=30.5"])
    assert "env.obstacle_max=30.5" in str(err.value) and "whole" in str(err.value)
    compose("train", ["env.obstacle_min=30.2", "env.obstacle_max=31"])


def test_every_violation_is_listed_in_one_paragraph():
    with pytest.raises(ConfigError) as err:
        compose("train", ["train.epochs=0", "train.lr=-1", "evaluate.suites=[]"])
    message = str(err.value)
    assert "train.epochs=0" in message and "train.lr=-1" in message and "evaluate.suites=[]" in message
    assert "\n" not in message and "Fix the values, in the override or in the conf/ file" in message


def test_good_edges_pass():
    compose(
        "train",
        [
            "train.ema=0",
            "train.patience=0",
            "train.device=cpu",
            "human.epsilon=1",
            "env.gamma=1",
            "env.obstacle_min=100",
            "model.target_update=1",
            "preprocess.val_fraction=0.99",
            "collect.obstacle_counts=[]",
            "collect.name=recorded.v2_take-3+",
        ],
    )


def test_games_may_be_zero_for_an_import():
    assert compose("collect", ["collect=import"]).collect.games == 0  # the import reads every recording


def test_a_bad_sweep_value_is_refused():
    with pytest.raises(ConfigError, match=r"train\.batch_size=0"):
        compose("train", ["train.batch_size=64,0"], multirun=True)


def _machine_has(device: str) -> bool:
    if device == "mps":
        return torch.backends.mps.is_available()
    return torch.cuda.is_available() and int(device.partition(":")[2] or 0) < torch.cuda.device_count()


@pytest.mark.parametrize("device", ["cuda", "cuda:3", "mps"])
def test_a_missing_device_names_train_device(device):
    if _machine_has(device):
        pytest.skip(f"this machine has {device}")
    with pytest.raises(GuidepipeError, match=f"train.device={device}") as err:
        pick_device(device)
    assert "train.device=auto" in str(err.value) and "train.device=cpu" in str(err.value)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize("device", ["cuda", "cuda:3", "mps"])
def test_a_missing_device_is_refused_at_compose(device):
    if _machine_has(device):
        pytest.skip(f"this machine has {device}")
    with pytest.raises(ConfigError, match=f"train.device={device} is not available"):
        compose("train", [f"train.device={device}"])
    compose("train", [f"train.device={device}"], ranges=False)  # --help still shows the value


def test_cpu_and_auto_devices():
    assert pick_device("cpu").type == "cpu"
    assert pick_device("auto").type in ("cpu", "cuda")


@pytest.mark.parametrize("below", ["", "sub/root"])
def test_a_root_under_a_file_is_refused_at_compose(tmp_path, below):
    """Hydra could not make its run dir there: a NotADirectoryError traceback."""
    (tmp_path / "file").write_text("")
    root = tmp_path / "file" / below if below else tmp_path / "file"
    with pytest.raises(ConfigError, match=r"paths.root=.* is a file, not a folder"):
        compose("collect", [f"paths.root={root}"])
    compose("collect", [f"paths.root={tmp_path / 'not' / 'made' / 'yet'}"])  # made when missing


def test_cli_refuses_zero_epochs_before_any_work(tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "guidepipe.cli", "train", "train.epochs=0", f"paths.root={tmp_path}"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=120,
    )
    assert result.returncode == 2
    assert "train.epochs=0" in result.stderr and "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1  # one paragraph
    assert not (tmp_path / "outputs").exists()  # no run folder, no checkpoints, no MLflow database


@pytest.mark.parametrize(
    ("overrides", "hint"),
    [(["collect.gmaes=6"], "collect.games"), (["collect=import", "collect.pth=x"], "collect.path"),
     (["colect.games=6"], "collect")],
)  # fmt: skip
def test_a_misspelt_key_is_refused_with_the_nearest_real_key(overrides, hint):
    with pytest.raises(ConfigError) as err:
        compose("collect", overrides)
    message = str(err.value)
    assert f"(did you mean {hint}?)" in message and "\n" not in message and "reference_type" not in message


def test_a_wrong_type_or_group_option_gets_no_key_hint_and_no_search_path():
    with pytest.raises(ConfigError) as err:
        compose("train", ["train.epochs=abc"])
    assert "train.epochs" in str(err.value) and "did you mean" not in str(err.value)
    with pytest.raises(ConfigError) as err:
        compose("train", ["repr=foo"])
    message = str(err.value)
    assert "egocentric lidar pixel world" in message and "search path" not in message


def test_hesitating_and_pulling_away_add_up_to_at_most_one():
    """hesitate=0.7 with pull_away=0.6 was accepted and pulled away 30% of the time, not 60%: one draw
    decides both (guidepipe/env/human.py)."""
    with pytest.raises(
        ConfigError, match=r"human.pull_away=0.6 is out of range: it must be at most 1 - human.hesitate"
    ):
        compose("evaluate", ["human.hesitate=0.7", "human.pull_away=0.6"])
    assert compose("evaluate", ["human.hesitate=0.4", "human.pull_away=0.6"]).human.pull_away == 0.6
