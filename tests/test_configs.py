"""Every config in conf/ composes against the typed schema."""

from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from omegaconf import OmegaConf

from guidepipe.config import register_configs

CONF = Path(__file__).resolve().parents[1] / "conf"
SKIP_GROUPS = {"hydra"}  # launcher configs compose only with their plugin, checked in tests/test_tracking.py


def _options():
    for group in sorted(p for p in CONF.iterdir() if p.is_dir() and p.name not in SKIP_GROUPS):
        for yaml in sorted(group.glob("*.yaml")):
            key = f"{group.name}={yaml.stem}"
            yield key
            if group.name == "env":
                yield f"env@collect_env={yaml.stem}"


@pytest.mark.parametrize("override", list(_options()))
def test_config_composes(override):
    register_configs()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose("config", overrides=["stage=evaluate", override])
    assert cfg.stage == "evaluate"
    assert cfg.env.goal_radius > 0 and cfg.collect_env.n_obstacles >= 0


def test_presets_match_the_design():
    register_configs()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose("config", overrides=["stage=collect"])
        imported = compose("config", overrides=["stage=collect", "collect=import"])
        chosen = compose("config", overrides=["stage=collect", "collect=import", "env@collect_env=paper"])
        recordings = compose("config", overrides=["stage=train", "experiment=recordings"])
    assert cfg.env.name == "paper" and cfg.env.goal_radius == 37.5
    # scripted games are played on the recordings' maps by default, like the imported ones
    assert cfg.collect_env.name == "recordings" and not cfg.collect.obstacle_counts
    assert imported.collect_env.name == "recordings" and imported.collect_env.goal_radius == 12.5
    assert imported.collect_env.n_obstacles == 6 and cfg.human.epsilon == 0.12
    assert chosen.collect_env.name == "paper"  # the command line still wins
    assert recordings.collect.source == "import" and recordings.collect_env.name == "recordings"
    assert recordings.train.keyframe_weight == 10.0 and cfg.train.keyframe_weight == 1.0


def test_rebuilt_commands_start_from_the_root_configs_defaults():
    """guidepipe.data.keys rebuilds commands against conf/config.yaml's defaults: they must agree."""
    from omegaconf import OmegaConf

    from guidepipe.data.keys import DEFAULT_CHOICE

    defaults = {}
    for entry in OmegaConf.to_container(OmegaConf.load(CONF / "config.yaml"))["defaults"]:
        if isinstance(entry, dict):
            ((key, value),) = entry.items()
            defaults[key.split("@")[-1]] = value  # env@collect_env -> collect_env
    assert {name: defaults[name] for name in DEFAULT_CHOICE if name in defaults} == {
        name: choice for name, choice in DEFAULT_CHOICE.items() if name in defaults
    }
    assert defaults["collect_env"] == DEFAULT_CHOICE["collect_env"]


def test_the_recordings_path_follows_paths_shared():
    from guidepipe.cli import compose as compose_stage

    default = compose_stage("collect", ["collect=import"])
    assert default.collect.path == "../shared/datasets/human-human-smallmap/raw"
    moved = compose_stage("collect", ["collect=import", "paths.shared=/data/shared"])
    assert moved.collect.path == "/data/shared/datasets/human-human-smallmap/raw"


def test_the_top_level_seed_seeds_collect_preprocess_and_train():
    from guidepipe.cli import compose as compose_stage

    cfg = compose_stage("all", ["seed=5"])
    assert (cfg.collect.seed, cfg.preprocess.seed, cfg.train.seed, cfg.evaluate.seed) == (5, 5, 5, 12345)
    assert compose_stage("all", ["seed=5", "collect.seed=7"]).collect.seed == 7
    default = compose_stage("all", [])
    assert (default.collect.seed, default.preprocess.seed, default.train.seed) == (0, 0, 0)


def test_the_typed_schema_defaults_are_the_configs_defaults():
    """Code that builds a config from the dataclasses (OmegaConf.structured(GuidepipeConfig)) gets
    what `guidepipe all` composes: it got 100 scripted games of one skill and only the baseline."""
    from guidepipe.cli import compose as compose_stage
    from guidepipe.config import GuidepipeConfig
    from guidepipe.data.keys import _flat

    composed = _flat(OmegaConf.to_container(compose_stage("all", []), resolve=True), "")
    schema = _flat(OmegaConf.to_container(OmegaConf.structured(GuidepipeConfig), resolve=False), "")
    differ = {k for k in composed.keys() | schema.keys() if composed.get(k, "-") != schema.get(k, "-")}
    # the stage is the command's; the route hint and the pull flags are conf/repr/lidar.yaml's, off
    # for the other reprs
    assert differ == {"stage", "repr.route", "repr.pull_safety"}


def test_hydra_alone_composes_the_configs_without_importing_guidepipe(tmp_path):
    """Another client of conf/ (a notebook, its own Hydra app) uses Hydra's API and never calls
    register_configs(); the hydra_plugins module registers the schema and resolvers when Hydra starts."""
    import subprocess
    import sys

    script = f"""
import sys
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf
with initialize_config_dir(config_dir={str(CONF)!r}, version_base="1.3"):
    cfg = compose("config", overrides=["stage=train", "model=afbc", "paths.root={tmp_path}"], return_hydra_config=True)
assert OmegaConf.get_type(cfg.model).__name__ == "ModelConfig", OmegaConf.get_type(cfg.model)
assert cfg.hydra.run.dir.startswith({str(tmp_path / "outputs" / "runs" / "train")!r}), cfg.hydra.run.dir
try:
    with initialize_config_dir(config_dir={str(CONF)!r}, version_base="1.3"):
        compose("config", overrides=["stage=train", "model.critic_width=wide"])
except Exception as err:
    print("refused:", type(err).__name__)
print(cfg.model.critic_width, "guidepipe.cli" in sys.modules)
"""
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    lines = result.stdout.split("\n")
    assert "refused: ConfigCompositionException" in lines  # typed: a width must be an int
    assert "256 False" in lines


def test_a_repr_file_that_starts_from_lidar_keeps_its_route_hint(tmp_path, monkeypatch):
    """The README's recipe for a variant of an option (a file of `name: lidar` alone dropped the hint)."""
    import shutil

    from guidepipe.cli import compose as guidepipe_compose
    from guidepipe.cli import conf_dir

    shutil.copytree(conf_dir(), tmp_path / "conf")
    (tmp_path / "conf" / "repr" / "lidar_small.yaml").write_text("defaults: [lidar, _self_]\nn_rays: 36\n")
    monkeypatch.setenv("GUIDEPIPE_CONF", str(tmp_path / "conf"))
    r = guidepipe_compose("preprocess", ["repr=lidar_small"]).repr
    assert (r.name, r.n_rays, r.route) == ("lidar", 36, True)
