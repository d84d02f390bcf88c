"""The collect and preprocess stages: determinism, reuse, refusal of stale data, interrupted writes."""

from __future__ import annotations

import re
import shlex

import numpy as np
import pytest

from guidepipe import representations
from guidepipe.data import keys, processed
from guidepipe.data.idle import idle_mask
from guidepipe.data.processed import load_processed
from guidepipe.data.raw import read_raw
from guidepipe.errors import GuidepipeError
from guidepipe.stages import collect, preprocess
from guidepipe.tracking import NullTracker

SMALL = ("collect.games=4", "collect.seed=5", "collect.max_steps=80")  # short games keep this file fast
# A skill with pauses, so the data has idle frames to remove.
PAUSING = "collect.skills=[{name:slow,weight:1.0,pause_prob:0.05,pause_len:4,wrong_move_prob:0.05}]"


@pytest.fixture(scope="module")
def shared_root(tmp_path_factory, compose_at):
    """One small collected dataset (with idle frames) for the preprocess tests of this module."""
    root = tmp_path_factory.mktemp("collected")
    collect.run(compose_at(root, *SMALL, PAUSING), NullTracker())
    return root


@pytest.fixture
def pre_cfg(shared_root, compose_at):
    return lambda *overrides: compose_at(shared_root, *SMALL, PAUSING, *overrides, stage="preprocess")


def _files(path):
    return {p.name: p.read_bytes() for p in sorted(path.iterdir())}


def test_same_seed_gives_identical_files(compose_cfg, tmp_path):
    a = collect.run(compose_cfg(*SMALL, "paths.raw=a"), NullTracker())
    b = collect.run(compose_cfg(*SMALL, "paths.raw=b"), NullTracker())
    assert _files(tmp_path / "a" / "scripted") == _files(tmp_path / "b" / "scripted")
    assert read_raw(a["path"]).content_hash == read_raw(b["path"]).content_hash
    c = collect.run(compose_cfg(*SMALL, "collect.seed=6", "paths.raw=c"), NullTracker())
    assert read_raw(c["path"]).content_hash != read_raw(a["path"]).content_hash


def test_scripted_frames_follow_the_schema(shared_root, compose_at):
    result = collect.run(compose_at(shared_root, *SMALL, PAUSING), NullTracker())
    assert result["reused"]
    ds = read_raw(result["path"])
    f = ds.frames
    assert f.episode.nunique() == 4 and (f.skill == 0).all()
    assert (f.groupby("episode").t.apply(lambda t: (t.diff().dropna() == 1).all())).all()
    last = f.groupby("episode").tail(1)
    assert (last.terminal | last.truncated).all() and not (f.terminal | f.truncated).drop(last.index).any()
    assert idle_mask(f).sum() == result["counts"]["idle_frames"] > 0
    # Positions are the state before the frame: the next frame starts where this one ended.
    first = f.groupby("episode").head(1)
    assert (first[["robot_x", "robot_y"]].to_numpy() == first[["human_x", "human_y"]].to_numpy()).all()


def test_the_manifest_names_the_rules_the_games_were_played_by(shared_root, compose_at):
    """collect.max_steps (not collect_env.max_steps) is the step limit; the taut margin resolved."""
    from guidepipe.env.params import EnvParams, HumanParams, RewardWeights

    ds = read_raw(collect.run(compose_at(shared_root, *SMALL, PAUSING), NullTracker())["path"])
    rules = dict(ds.manifest["rules"])
    assert rules["max_steps"] == 80 and ds.manifest["config"]["collect_env"]["max_steps"] == 300
    assert rules["human"]["taut_margin"] == 0.5 and rules["goal_radius"] == 12.5
    human, rewards = HumanParams(**rules.pop("human")), RewardWeights(**rules.pop("rewards"))
    params = EnvParams(**rules, human=human, rewards=rewards)
    longest = ds.frames.groupby("episode").size().max()
    assert longest <= params.max_steps


def test_rerun_reuses_and_a_changed_config_is_refused(compose_cfg, tmp_path):
    first = collect.run(compose_cfg(*SMALL), NullTracker())
    stamp = (tmp_path / "data/raw/scripted/frames.parquet").stat().st_mtime_ns
    again = collect.run(compose_cfg(*SMALL), NullTracker())
    assert again["reused"] and not first["reused"]
    assert (tmp_path / "data/raw/scripted/frames.parquet").stat().st_mtime_ns == stamp
    with pytest.raises(
        GuidepipeError, match=r"different config \(collect.games: 4 -> 5\).*collect.name=scripted-"
    ):
        collect.run(compose_cfg(*SMALL, "collect.games=5"), NullTracker())
    with pytest.raises(GuidepipeError, match="collect_human.epsilon: 0.12 -> 0.3"):
        preprocess.run(compose_cfg(*SMALL, "collect_human.epsilon=0.3", stage="preprocess"), NullTracker())


def test_collect_neither_reuses_nor_overwrites_live_data_of_the_documented_recipe(compose_cfg):
    """docs/reference.md's recipe for another tool gives live games the scripted config's hash, and collect
    compared only the hash: asked for scripted games under that name it said the live ones were "up to
    date" and did nothing. preprocess still takes them, as documented."""
    from guidepipe.data.raw import write_raw

    played = read_raw(collect.run(compose_cfg(*SMALL), NullTracker())["path"])
    live = (*SMALL, "collect.name=live-1")
    cfg = compose_cfg(*live)
    fp = collect.fingerprint(cfg)
    manifest = {"source": "live", "name": "live-1", "config": fp["config"], "config_hash": fp["config_hash"]}
    target = keys.raw_dir(cfg)
    write_raw(target, played.frames.assign(skill=np.int8(-1)), played.maps, manifest)
    written = _files(target)
    refusal = r"live-1 holds 'live' data, not games of collect.source=scripted"
    with pytest.raises(GuidepipeError, match=refusal) as err:
        collect.run(cfg, NullTracker())
    assert "collect.name=live-1-scripted" in str(err.value) and "or delete" in str(err.value)
    assert _files(target) == written
    assert sorted(p.name for p in target.parent.iterdir()) == ["live-1", "scripted"]  # nothing set aside
    pre = compose_cfg(*live, "repr=world", stage="preprocess")
    preprocess.run(pre, NullTracker())
    assert load_processed(pre).meta["source"]["name"] == "live-1"


def test_another_discount_or_env_step_limit_uses_the_same_games(compose_cfg, tmp_path):
    """collect_env.gamma (preprocess discounts the returns) and collect_env.max_steps (scripted games end at
    collect.max_steps) were part of the games' identity: preprocess with another gamma was refused with
    "collect this one under its own name", which would have played the same games again."""
    first = collect.run(compose_cfg(*SMALL), NullTracker())
    assert collect.run(compose_cfg(*SMALL, "collect_env.gamma=0.9"), NullTracker())["reused"]
    assert collect.run(compose_cfg(*SMALL, "collect_env.max_steps=301"), NullTracker())["reused"]
    cfg = compose_cfg(*SMALL, "repr=world", "collect_env.gamma=0.9", stage="preprocess")
    preprocess.run(cfg, NullTracker())
    ds = load_processed(cfg)
    assert ds.meta["gamma"] == 0.9 and ds.meta["source"]["path"] == first["path"]
    default = compose_cfg(*SMALL, "repr=world", stage="preprocess")
    assert keys.processed_dir(default) != keys.processed_dir(cfg)  # the returns differ: features of their own


def test_scripted_data_of_an_older_simulator_is_collected_again(compose_cfg, tmp_path, monkeypatch, capsys):
    collect.run(compose_cfg(*SMALL), NullTracker())
    monkeypatch.setattr(collect, "SIMULATOR_VERSION", collect.SIMULATOR_VERSION + 1)  # the rules changed
    with pytest.raises(GuidepipeError, match=r"older simulator .*run `guidepipe collect"):
        preprocess.run(compose_cfg(*SMALL, stage="preprocess"), NullTracker())
    old_frames = (tmp_path / "data/raw/scripted/frames.parquet").read_bytes()
    again = collect.run(compose_cfg(*SMALL), NullTracker())
    out = capsys.readouterr().out
    assert not again["reused"] and "older simulator" in out
    # kept, not deleted: following preprocess's advice replaced data another tool may have written
    kept = tmp_path / f"data/raw/scripted.simulator-{collect.SIMULATOR_VERSION - 1}"
    assert f"kept at {kept}" in out and (kept / "frames.parquet").read_bytes() == old_frames
    manifest = read_raw(tmp_path / "data/raw/scripted").manifest
    assert manifest["config"]["simulator"] == collect.SIMULATOR_VERSION
    assert collect.run(compose_cfg(*SMALL), NullTracker())["reused"]  # and then reused
    with pytest.raises(GuidepipeError, match="collect.games: 4 -> 5"):  # other settings: still refused
        collect.run(compose_cfg(*SMALL, "collect.games=5"), NullTracker())
    monkeypatch.undo()  # an older guidepipe meets the newer simulator's data: left alone, refused
    with pytest.raises(GuidepipeError, match=r"simulator: \d+ -> \d+"):
        collect.run(compose_cfg(*SMALL), NullTracker())


def test_raw_data_changed_since_written_is_collected_again_and_kept(compose_cfg, tmp_path, capsys):
    """collect said "up to date" for parquet files edited after writing; preprocess then refused them."""
    import pandas as pd

    collect.run(compose_cfg(*SMALL), NullTracker())
    target = tmp_path / "data/raw/scripted"
    good = (target / "frames.parquet").read_bytes()
    frames = pd.read_parquet(target / "frames.parquet")
    frames.loc[3, "robot_action"] = (frames.loc[3, "robot_action"] + 1) % 5
    frames.to_parquet(target / "frames.parquet", index=False)
    edited = (target / "frames.parquet").read_bytes()
    capsys.readouterr()
    again = collect.run(compose_cfg(*SMALL), NullTracker())
    out = capsys.readouterr().out
    assert not again["reused"] and "up to date" not in out and "changed after writing" in out
    kept = tmp_path / "data/raw/scripted.changed"
    assert f"kept at {kept}" in out and (kept / "frames.parquet").read_bytes() == edited
    assert (target / "frames.parquet").read_bytes() == good  # the same games, played again
    assert read_raw(target).content_hash and collect.run(compose_cfg(*SMALL), NullTracker())["reused"]


def _collect_while_another_run_writes(monkeypatch, other_cfg):
    """Two jobs of one parallel sweep: the other run collects and writes while this one plays."""
    play = collect.collect_scripted

    def racing(cfg, console):
        monkeypatch.setattr(collect, "collect_scripted", play)
        collect.run(other_cfg, NullTracker())  # both found no dataset; the other finishes first
        return play(cfg, console)

    monkeypatch.setattr(collect, "collect_scripted", racing)


def test_a_dataset_of_other_settings_written_meanwhile_is_refused_and_kept(
    compose_cfg, tmp_path, monkeypatch
):
    """`collect -m seed=1,2 collect.name=x hydra/launcher=joblib`: both jobs exited 0, the second
    dataset replacing the first."""
    _collect_while_another_run_writes(monkeypatch, compose_cfg(*SMALL))
    with pytest.raises(GuidepipeError, match=r"different config \(collect.seed: 5 -> 6\)") as raced:
        collect.run(compose_cfg(*SMALL, "collect.seed=6"), NullTracker())
    monkeypatch.undo()
    with pytest.raises(GuidepipeError) as sequential:
        collect.run(compose_cfg(*SMALL, "collect.seed=6"), NullTracker())
    assert str(raced.value) == str(sequential.value)
    raw = tmp_path / "data/raw"
    assert read_raw(raw / "scripted").manifest["seed"] == 5 and [p.name for p in raw.iterdir()] == [
        "scripted"
    ]


def test_the_same_games_written_meanwhile_are_kept_as_up_to_date(compose_cfg, tmp_path, monkeypatch, capsys):
    _collect_while_another_run_writes(monkeypatch, compose_cfg(*SMALL))
    frames = tmp_path / "data/raw/scripted/frames.parquet"
    result = collect.run(compose_cfg(*SMALL, "collect_env.gamma=0.9"), NullTracker())  # the same games
    assert result["reused"] and "up to date" in capsys.readouterr().out
    assert read_raw(frames.parent).manifest["config"]["collect_env"]["gamma"] != 0.9  # the other run's
    assert [p.name for p in frames.parent.parent.iterdir()] == ["scripted"]


def test_features_written_meanwhile_by_the_same_config_are_kept(pre_cfg, monkeypatch):
    cfg = pre_cfg("repr=world", "preprocess.seed=11")
    write = preprocess.write_processed
    inode = {}

    def racing(target, *args, **kwargs):
        monkeypatch.setattr(preprocess, "write_processed", write)
        preprocess.run(cfg, NullTracker())  # the other job writes first
        inode["theirs"] = (target / "obs.npy").stat().st_ino
        return write(target, *args, **kwargs)

    monkeypatch.setattr(preprocess, "write_processed", racing)
    preprocess.run(cfg, NullTracker())
    target = keys.processed_dir(cfg)
    assert (target / "obs.npy").stat().st_ino == inode["theirs"]  # kept, not replaced under a reader
    assert not [p for p in target.parent.iterdir() if p.name.startswith(f".{target.name}")]


def test_preprocess_of_data_collected_otherwise_names_a_command_with_one_collect_name(compose_cfg):
    collect.run(compose_cfg(*SMALL, "collect.name=mine"), NullTracker())
    cfg = compose_cfg(*SMALL, "collect.name=mine", "collect.seed=6", stage="preprocess")
    with pytest.raises(GuidepipeError, match=r"collect.seed: 5 -> 6") as err:
        preprocess.run(cfg, NullTracker())
    command = re.search(r"`(guidepipe collect [^`]*)`", str(err.value)).group(1)
    assert command.count("collect.name=") == 1 and command.endswith("collect.name=<new name>")
    assert "collect.seed=6" in command


def test_missing_raw_names_the_collect_command(compose_cfg, tmp_path):
    with pytest.raises(GuidepipeError) as err:
        preprocess.run(compose_cfg(*SMALL, "repr=world", stage="preprocess"), NullTracker())
    command = re.search(r"`guidepipe collect ([^`]*)`", str(err.value)).group(1)
    assert shlex.split(command) == [*SMALL, f"paths.root={tmp_path}"]  # repr is not a collect option


def test_preprocess_removes_idle_splits_and_reuses(pre_cfg):
    cfg = pre_cfg("repr=world", "preprocess.val_fraction=0.25")
    result = preprocess.run(cfg, NullTracker())
    ds = load_processed(cfg)
    raw = read_raw(keys.raw_dir(cfg))
    assert result["frames_removed"] == idle_mask(raw.frames).sum() > 0
    assert len(ds.obs) == len(ds.transitions) == len(raw.frames) - result["frames_removed"]
    assert ds.obs.dtype == np.float32 and np.isfinite(ds.obs).all()
    assert ds.transitions.groupby("episode").split.nunique().max() == 1
    assert ds.transitions.split.value_counts().to_dict().keys() == {"train", "val"}
    assert (
        ds.meta["source"]["content_hash"] == raw.content_hash
        and ds.meta["frames_removed"] == result["frames_removed"]
    )
    assert preprocess.run(cfg, NullTracker())["reused"]


@pytest.mark.parametrize("damage", ["truncated", "rows reversed"])
def test_damaged_or_unchecked_features_are_built_again_not_reused(pre_cfg, capsys, damage):
    """preprocess said "up to date" for a truncated obs.npy (train failed on it) and for features
    changed in place (train learned from them without a word)."""

    cfg = pre_cfg("repr=world")
    preprocess.run(cfg, NullTracker())
    target = keys.processed_dir(cfg)
    good = (target / "obs.npy").read_bytes()
    if damage == "truncated":
        (target / "obs.npy").write_bytes(good[: len(good) // 2])
    elif damage == "rows reversed":
        obs = np.load(target / "obs.npy")
        np.save(target / "obs.npy", obs[::-1].copy())
        with pytest.raises(GuidepipeError, match="does not match the content hash in meta.json"):
            load_processed(cfg)  # train refuses them too
    capsys.readouterr()
    result = preprocess.run(cfg, NullTracker())
    out = capsys.readouterr().out
    assert not result["reused"] and "up to date" not in out
    assert "Building it again" in out and "run preprocess again" not in out
    assert (target / "obs.npy").read_bytes() == good and load_processed(cfg).meta["content_hash"]


def test_features_from_before_the_checksum_are_used_as_they_are(pre_cfg):
    import json

    cfg = pre_cfg("repr=world")
    preprocess.run(cfg, NullTracker())
    meta_path = keys.processed_dir(cfg) / "meta.json"
    meta = json.loads(meta_path.read_text())
    del meta["content_hash"]
    meta_path.write_text(json.dumps(meta))
    assert preprocess.run(cfg, NullTracker())["reused"] and "content_hash" not in load_processed(cfg).meta


def test_preprocess_features_equal_the_online_path(pre_cfg):
    from guidepipe import representations
    from guidepipe.config import env_params
    from guidepipe.data.raw import maps_arrays

    cfg = pre_cfg("repr=egocentric")
    preprocess.run(cfg, NullTracker())
    ds = load_processed(cfg)
    raw = read_raw(keys.raw_dir(cfg)).frames
    row = raw.index[(raw.episode == 2) & (raw.t == 10)][0]
    _, goal, obstacles, mask = maps_arrays(read_raw(keys.raw_dir(cfg)).maps)
    f = raw.loc[[row]]
    state = representations.states_from_arrays(
        f[["robot_x", "robot_y"]].to_numpy(),
        f[["human_x", "human_y"]].to_numpy(),
        goal[[2]],
        obstacles[[2]],
        mask[[2]],
    )
    rep = representations.build(cfg.repr, env_params(cfg.collect_env, cfg.human))
    at = np.flatnonzero((ds.transitions.episode == 2).to_numpy() & (ds.transitions.t == 10).to_numpy())[0]
    np.testing.assert_array_equal(ds.obs[at], rep(state)[0])


@pytest.mark.parametrize("name", ["lidar", "pixel"])
def test_the_gym_env_on_a_dataset_gives_its_features_on_the_papers_rules(pre_cfg, name):
    """Data collected at goal radius 12.5, played on env=paper (37.5): dataset= keeps the data's goal
    disc in the features, where repr= would draw the paper's."""
    from guidepipe.data.raw import maps_arrays
    from guidepipe.env.gym import GuideLeashEnv

    cfg = pre_cfg(f"repr={name}")
    preprocess.run(cfg, NullTracker())
    ds = load_processed(cfg)
    env = GuideLeashEnv(env="paper", dataset=str(keys.processed_dir(cfg)))
    assert env.params.goal_radius == 37.5 and env.representation.geometry.goal_radius == 12.5
    raw = read_raw(keys.raw_dir(cfg))
    ids, goal, obstacles, mask = maps_arrays(raw.maps)
    kept = raw.frames.set_index(["episode", "t"]).loc[
        list(zip(ds.transitions.episode, ds.transitions.t, strict=True))
    ]
    episode = np.searchsorted(ids, ds.transitions.episode.to_numpy())  # each row's map
    state = representations.states_from_arrays(
        kept[["robot_x", "robot_y"]].to_numpy(), kept[["human_x", "human_y"]].to_numpy(),
        goal[episode], obstacles[episode], mask[episode],
    )  # fmt: skip
    np.testing.assert_array_equal(env.features(state), np.asarray(ds.obs))
    own = GuideLeashEnv(env="paper", repr=name)  # the paper's goal disc: other features for the same states
    assert not np.array_equal(own.features(state), np.asarray(ds.obs))
    assert env.observation_space.shape == ds.obs.shape[1:]
    with pytest.raises(GuidepipeError, match="dataset="):
        GuideLeashEnv(dataset=str(keys.processed_dir(cfg)), repr=name)


def test_interrupted_preprocess_leaves_nothing_complete(pre_cfg, monkeypatch):
    cfg = pre_cfg("repr=world", "preprocess.seed=9")

    def killed(*args, **kwargs):
        raise KeyboardInterrupt  # killed after obs.npy was written, before the table and meta

    monkeypatch.setattr(processed, "_write_transitions", killed)
    with pytest.raises(KeyboardInterrupt):
        preprocess.run(cfg, NullTracker())
    target = keys.processed_dir(cfg)
    assert not target.exists() and not [
        p for p in target.parent.iterdir() if p.name.startswith(f".{target.name}")
    ]
    with pytest.raises(GuidepipeError, match="guidepipe preprocess"):
        load_processed(cfg)
    monkeypatch.undo()
    assert not preprocess.run(cfg, NullTracker())["reused"]  # the next run does the work
    assert len(load_processed(cfg).transitions) > 0


def test_preprocess_history_equals_a_live_agents_memory(pre_cfg):
    """With repr.history the stored features of every kept frame equal what an agent that saw
    every step (idle ones too) computes online with its PastPositions buffer."""
    from guidepipe import representations
    from guidepipe.config import env_params
    from guidepipe.data.raw import maps_arrays
    from guidepipe.representations.history import PastPositions

    cfg = pre_cfg("repr=egocentric", "repr.history=3")
    preprocess.run(cfg, NullTracker())
    ds = load_processed(cfg)
    raw = read_raw(keys.raw_dir(cfg))
    frames = raw.frames[raw.frames.episode == 1].sort_values("t")
    assert idle_mask(frames).any()  # the buffer must also advance over removed frames
    _, goal, obstacles, mask = maps_arrays(raw.maps)
    rep = representations.build(cfg.repr, env_params(cfg.collect_env, cfg.human))
    buffer = PastPositions(3)
    online = {}
    for i, (_, f) in enumerate(frames.iterrows()):
        state = representations.states_from_arrays(
            [[f.robot_x, f.robot_y]], [[f.human_x, f.human_y]], goal[[1]], obstacles[[1]], mask[[1]]
        )
        if i == 0:
            buffer.reset(state)
        online[int(f.t)] = rep(state, buffer.get(state))[0]
        buffer.push(state)
    rows = np.flatnonzero(ds.transitions.episode.to_numpy() == 1)
    assert len(rows) < len(frames)
    for row in rows:
        np.testing.assert_array_equal(ds.obs[row], online[int(ds.transitions.t.iloc[row])])


def test_one_game_is_refused_before_features_are_written(compose_cfg, tmp_path):
    one = (*SMALL, "collect.games=1", "collect.name=one")
    collect.run(compose_cfg(*one), NullTracker())
    with pytest.raises(GuidepipeError, match="needs at least 2") as err:
        preprocess.run(compose_cfg(*one, "repr=world", stage="preprocess"), NullTracker())
    assert "collect.games" in str(err.value)
    assert not list((tmp_path / "data" / "processed").glob("one-*"))


def test_a_dataset_whose_frames_are_all_idle_is_refused(compose_cfg, tmp_path):
    """Idle removal keeps the frames that end an episode, so an all-idle dataset left a few STAY rows
    that trained a policy to 100% validation accuracy instead of being refused as empty."""
    from guidepipe.data.raw import write_raw
    from guidepipe.env.params import STAY

    named = (*SMALL, "collect.name=idle")
    collect.run(compose_cfg(*named), NullTracker())
    raw = read_raw(keys.raw_dir(compose_cfg(*named)))
    assert (raw.frames["terminal"] | raw.frames["truncated"]).any()  # episode ends survive idle removal
    frames = raw.frames.assign(robot_action=np.int8(STAY), human_action=np.int8(STAY))
    manifest = {k: v for k, v in raw.manifest.items() if k not in ("counts", "content_hash")}
    write_raw(raw.path, frames, raw.maps, manifest)
    with pytest.raises(GuidepipeError, match="both players STAY in all .* frames"):
        preprocess.run(compose_cfg(*named, "repr=world", stage="preprocess"), NullTracker())
    assert not list((tmp_path / "data" / "processed").glob("idle-*"))


@pytest.mark.parametrize("name", ["world", "egocentric"])
def test_maps_with_more_obstacles_than_slots_are_named_before_features_are_written(pre_cfg, name):
    """The error used to come from deep in the feature code, without saying which maps were too full."""
    cfg = pre_cfg(f"repr={name}", "repr.max_obstacles=3")
    raw = read_raw(keys.raw_dir(cfg))
    too_full = raw.maps.loc[raw.maps["n_obstacles"] > 3, "episode"].tolist()
    assert too_full  # the default collection maps hold 6 obstacles
    with pytest.raises(GuidepipeError, match=r"repr.max_obstacles=3") as err:
        preprocess.run(cfg, NullTracker())
    message = str(err.value)
    assert f"episode(s) {', '.join(map(str, too_full[:10]))}" in message
    assert f"repr.max_obstacles={int(raw.maps['n_obstacles'].max())}" in message
    target = keys.processed_dir(cfg)
    assert not target.exists() and not list(target.parent.glob(f".{target.name}*"))  # nor a temporary one


def test_a_raw_manifest_with_a_wrong_or_missing_hash_names_what_to_fix(compose_cfg, tmp_path):
    """Another tool's manifest with the right config but not its hash was refused for a "different
    config ()"; one without a content_hash as changed "after writing"."""
    import json

    collect.run(compose_cfg(*SMALL), NullTracker())
    path = tmp_path / "data/raw/scripted/manifest.json"
    manifest = json.loads(path.read_text())
    path.write_text(json.dumps({**manifest, "config_hash": "abc"}))
    with pytest.raises(GuidepipeError, match=r"its config is this one, but its config_hash \(abc\)"):
        preprocess.run(compose_cfg(*SMALL, stage="preprocess"), NullTracker())
    path.write_text(json.dumps({k: v for k, v in manifest.items() if k != "content_hash"}))
    with pytest.raises(GuidepipeError, match="manifest.json has no content_hash .*write_raw"):
        read_raw(tmp_path / "data/raw/scripted")


def test_the_pull_flags_simulate_the_collected_games_human(compose_cfg):
    """Scripted games' human is part of their address, and the features' pull flags simulate its rules."""
    cfg = compose_cfg(
        *SMALL, "collect.games=2", "collect_human.follow_steps=5", "collect_human.taut_margin=1.0"
    )
    collect.run(cfg, NullTracker())
    cfg = compose_cfg(
        *SMALL,
        "collect.games=2",
        "collect_human.follow_steps=5",
        "collect_human.taut_margin=1.0",
        stage="preprocess",
    )
    preprocess.run(cfg, NullTracker())
    geometry = load_processed(cfg).meta["representation"]["geometry"]
    assert geometry["follow_steps"] == 5.0 and geometry["taut_margin"] == 1.0
