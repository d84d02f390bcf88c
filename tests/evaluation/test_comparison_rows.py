"""Rows of the representation comparison merge with earlier rows of the same data and games."""

from guidepipe.stages.all_stages import comparison_row, merge_rows

CONTEXT = {"dataset": "scripted", "collect_hash": "abc", "evaluate_seed": 1, "games": 200, "played_on": "e"}


def row(repr_name, val_acc, agent="bc"):
    return {"repr": repr_name, "agent": agent, "val_acc": val_acc, "success": {}}


def test_new_rows_replace_their_own_and_keep_the_others():
    previous = {"context": CONTEXT, "rows": [row("world", 0.5), row("lidar", 0.6)]}
    merged = merge_rows(previous, CONTEXT, [row("lidar", 0.7), row("pixel", 0.4)])
    assert merged == [row("world", 0.5), row("lidar", 0.7), row("pixel", 0.4)]


def test_rows_of_other_data_or_games_are_dropped():
    previous = {"context": CONTEXT, "rows": [row("world", 0.5)]}
    for changed in ({"collect_hash": "def"}, {"evaluate_seed": 2}, {"games": 100}):
        assert merge_rows(previous, {**CONTEXT, **changed}, [row("pixel", 0.4)]) == [row("pixel", 0.4)]


def test_a_file_without_context_is_replaced():
    assert merge_rows({"rows": [row("world", 0.5)]}, CONTEXT, [row("lidar", 0.6)]) == [row("lidar", 0.6)]


def settings(name="lidar", route=True, n_rays=360):
    options = {"n_rays": n_rays, "max_range": 400 / 3, "history": 0, "human_clearance": False, "route": route}
    return {"name": name, "options": options}


def test_rows_of_other_repr_settings_are_kept_apart_and_labelled():
    """A lidar row of repr.route=false was replaced by (or sat unnamed beside) a lidar+route row."""
    from guidepipe.stages.report import _comparison_repr

    def measured(val_acc, **repr_options):
        return row("lidar", val_acc) | {"repr_settings": settings(**repr_options)}

    previous = {"context": CONTEXT, "rows": [measured(0.5, route=False), measured(0.6), row("lidar", 0.4)]}
    merged = merge_rows(previous, CONTEXT, [measured(0.7), measured(0.3, n_rays=180)])
    # the same settings are replaced (one row over seeds); other settings and an unrecorded row stay
    assert [r["val_acc"] for r in merged] == [0.5, 0.4, 0.7, 0.3]
    assert [_comparison_repr(r) for r in merged] == [
        "lidar", "lidar (settings not recorded)", "lidar+route", "lidar+route (n_rays=180)",
    ]  # fmt: skip


def test_validation_accuracy_is_the_mean_over_the_seeds_of_the_success():
    """Its validation accuracy was the first seed's, while its success was the mean over seeds."""
    fits = {0: {"best_val_acc": 0.6}, 1: {"best_val_acc": 0.7}, 2: {"best_val_acc": 0.8}}
    over_seeds = {"0-obs": {"success_rate": 0.5, "n_seeds": 2, "train_seeds": "0,2"}}
    got = comparison_row("lidar", settings(), "bc", fits, over_seeds)
    assert got["val_acc"] == 0.7 and got["val_acc_seeds"] == [0, 2]
    one = comparison_row(
        "lidar", settings(), "bc", {3: {"best_val_acc": 0.65}}, {"0-obs": {"success_rate": 1}}
    )
    assert one["val_acc"] == 0.65 and one["val_acc_seeds"] == [3]


def test_a_seed_without_its_accuracy_is_left_out_not_a_crash():
    """A reused model whose summary.json is gone comes back without best_val_acc."""
    fits = {0: {"best_val_acc": 0.6}, 1: {"checkpoint": "best.pt", "skipped": True}}
    over_seeds = {"0-obs": {"success_rate": 0.5, "n_seeds": 2, "train_seeds": "0,1"}}
    got = comparison_row("lidar", settings(), "bc", fits, over_seeds)
    assert got["val_acc"] == 0.6 and got["val_acc_seeds"] == [0]
    none = comparison_row("lidar", settings(), "bc", {1: fits[1]}, {"0-obs": {"success_rate": 1}})
    assert none["val_acc"] is None and none["val_acc_seeds"] == []


def test_games_against_another_human_or_env_are_another_context(compose_cfg):
    """A world row played against human=noisy replaced the default human's world row, beside the
    other reprs' default-human rows, in one table."""
    from guidepipe.stages.all_stages import comparison_context

    default = comparison_context(compose_cfg(stage="all"))
    assert comparison_context(compose_cfg(stage="all")) == default
    for other in ("human=noisy", "human.epsilon=0.3", "env.goal_radius=20"):
        assert comparison_context(compose_cfg(other, stage="all")) != default, other


def test_rows_written_before_the_env_and_human_were_recorded_count_as_the_defaults(compose_cfg):
    """An upgrade dropped every earlier row (a pixel row takes hours) at the next comparison run."""
    from guidepipe.stages.all_stages import comparison_context

    now = comparison_context(compose_cfg(stage="all"))
    before = {k: v for k, v in now.items() if k != "played_on"}
    merged = merge_rows({"context": before, "rows": [row("pixel", 0.4)]}, now, [row("lidar", 0.7)])
    assert merged == [row("pixel", 0.4), row("lidar", 0.7)]
    noisy = comparison_context(compose_cfg("human=noisy", stage="all"))
    assert merge_rows({"context": before, "rows": [row("pixel", 0.4)]}, noisy, [row("lidar", 0.7)]) == [
        row("lidar", 0.7)
    ]


def test_a_row_recorded_before_the_clearance_read_max_range_is_replaced_by_its_remeasure():
    """It was kept beside the new row: its recorded settings lack max_range, which they now hold."""
    options = {"max_obstacles": 6, "history": 0, "human_clearance": True, "route": False}
    old = {**row("world", 0.5), "repr_settings": {"name": "world", "options": options}}
    new = {
        **row("world", 0.6),
        "repr_settings": {"name": "world", "options": {**options, "max_range": 400 / 3}},
    }
    assert merge_rows({"context": CONTEXT, "rows": [old]}, CONTEXT, [new]) == [new]
    other = {**new, "repr_settings": {"name": "world", "options": {**options, "max_range": 50.0}}}
    assert merge_rows({"context": CONTEXT, "rows": [old]}, CONTEXT, [other]) == [old, other]
