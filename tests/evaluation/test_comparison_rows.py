"""Rows of the representation comparison merge with earlier rows of the same data and games."""

from guidepipe.stages.all_stages import merge_rows

CONTEXT = {"dataset": "scripted", "collect_hash": "abc", "evaluate_seed": 1, "games": 200}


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
