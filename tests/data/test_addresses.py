"""Addresses of processed data and models follow what changes them, and nothing else."""

from __future__ import annotations

import pytest
from omegaconf import OmegaConf

from guidepipe.data import keys
from guidepipe.stages.checkpoints import checkpoint_key

IMPORT = ("collect=import", "collect.path=../shared/datasets/human-human-smallmap/raw", "collect.name=rec")


def _addresses(compose_cfg, *overrides):
    cfg = compose_cfg(*overrides, stage="train")
    return keys.processed_dir(cfg).name, checkpoint_key(cfg)


@pytest.mark.parametrize(
    ("base", "unread"),
    [
        (("repr=world",), "repr.n_rays=90"),
        (("repr=world",), "repr.pixel_width=50"),
        (("repr=lidar",), "repr.max_obstacles=3"),
        (("repr=pixel",), "repr.n_rays=10"),
        (("repr=egocentric",), "repr.max_range=50"),
        (IMPORT, "human@collect_human=noisy"),  # recorded games: no human model plays in them
        ((), "collect_env.max_steps=301"),  # scripted games end at collect.max_steps
        (IMPORT, "collect_env.max_steps=301"),
        (
            IMPORT,
            "collect.seed=5",
        ),  # the importer reads the folder and the count, not the scripted games' keys
        (IMPORT, "collect.max_steps=50"),
        (IMPORT, "collect.obstacle_counts=[1,3]"),
        (IMPORT, "collect.skills=[{name:x,weight:1.0}]"),
        (IMPORT, "collect_env.n_obstacles=2"),  # an import's maps are its files'
        (IMPORT, "collect_env.obstacle_max=150"),
    ],
)
def test_a_setting_the_features_do_not_read_keeps_their_address(compose_cfg, base, unread):
    """Each made the same features (byte for byte) and the same model again under new names."""
    assert _addresses(compose_cfg, *base, unread) == _addresses(compose_cfg, *base)


@pytest.mark.parametrize(
    ("base", "read"),
    [
        (("repr=lidar",), "repr.n_rays=90"),
        (("repr=world",), "repr.max_obstacles=8"),
        (("repr=pixel",), "repr.pixel_width=50"),
        (("repr=world",), "repr.route=true"),  # appended features, for every representation but pixel
        ((), "repr.pull_safety=false"),  # on by default for lidar
        (("repr=world", "repr.human_clearance=true"), "repr.max_range=50"),  # the clearance's reach
        (("repr=egocentric", "repr.human_clearance=true"), "repr.max_range=50"),
        ((), "human@collect_human=noisy"),  # scripted games: the human plays in them
        ((), "collect.seed=5"),
        (IMPORT, "collect.games=2"),  # the first two recorded games
    ],
)
def test_a_setting_the_features_read_moves_their_address(compose_cfg, base, read):
    processed, model = _addresses(compose_cfg, *base, read)
    default_processed, default_model = _addresses(compose_cfg, *base)
    assert processed != default_processed and model != default_model


def test_a_switch_added_after_the_addresses_were_made_addresses_nothing_while_off(compose_cfg):
    """Data and models made before ``repr.pull_safety`` existed keep their names: off, it is left out of
    the hashed repr section, not written there as false."""
    off = compose_cfg("repr.pull_safety=false", stage="train")
    assert "pull_safety" not in keys.sections(off, ("repr",))["repr"]
    assert keys.sections(compose_cfg(stage="train"), ("repr",))["repr"]["pull_safety"] is True


def test_an_imports_unread_keys_are_held_at_the_values_the_import_config_gives_them(compose_cfg):
    """So the default import's addresses are the ones it had before they were held (the golden test
    pins them): the same values, spelt alike (30 and 30.0 are equal but hash apart)."""
    cfg = compose_cfg(*IMPORT, stage="train")
    for section, unread in (("collect", keys.IMPORT_UNREAD), ("collect_env", keys.IMPORT_UNREAD_ENV)):
        composed = OmegaConf.to_container(cfg[section], resolve=True)
        assert {k: composed[k] for k in unread} == unread
        assert all(type(composed[k]) is type(v) for k, v in unread.items())


def test_pull_flags_of_a_human_with_other_rules_are_addressed_apart_from_the_default_rules(compose_cfg):
    """Their features moved from the default rules to the human's (session 23); the default human's,
    a human differing in another way, recorded games, and features without the flags keep their names."""
    moved = compose_cfg("collect_human.taut_margin=1.0", stage="train")
    assert keys.sections(moved, ("repr",))["repr"]["pull_rules"] == "collect_human"
    for same in (
        (),
        ("collect_human.taut_margin=0.5",),  # the default, spelt out
        ("collect_human.epsilon=0.2",),
        ("collect_human.follow_steps=5", "repr.pull_safety=false"),
        (*IMPORT, "collect_human.follow_steps=5"),
    ):
        assert "pull_rules" not in keys.sections(compose_cfg(*same, stage="train"), ("repr",))["repr"], same


def test_an_imports_unread_keys_are_held_in_what_its_model_records_too(compose_cfg):
    """One address, one best.pt: the config a checkpoint keeps holds them as its address does."""
    from guidepipe.stages.checkpoints import learned_from

    default = learned_from(compose_cfg(*IMPORT, stage="train"))
    other = learned_from(compose_cfg(*IMPORT, "collect.seed=5", "collect_env.n_obstacles=2", stage="train"))
    assert other == default
