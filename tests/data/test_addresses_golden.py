"""Golden addresses: the names of the raw data, processed data, models and evaluation results of a set
of real configs (composed as the CLI composes them), pinned as literals.

A failure means an address moved: everyone with data, models or results made under that config
would collect, preprocess, train or evaluate again, as if they had none. Either it is a bug (a
refactor changed what a hash is taken of, or a new option is hashed while off instead of being left
out as keys.ADDED_OFF does): fix the code, not the literals. Or it is deliberate (a new features
schema, simulator or results version): say so in the commit and README's history, then update the
literals. A failure prints the whole new table under "Captured stdout call", ready to paste over
GOLDEN; ``PYTHONPATH=. python tests/data/test_addresses_golden.py`` prints it too.

Only config composition and key computation run here: no data is made.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from guidepipe.cli import compose
from guidepipe.data import keys
from guidepipe.stages.checkpoints import checkpoint_dir
from guidepipe.stages.collect import raw_config
from guidepipe.stages.evaluate_cache import cache_dir
from guidepipe.stages.variants import with_model

# name -> the overrides of `guidepipe all ...` (`make all` is the first: no overrides)
CASES = {
    "default": [],
    "no_pull_safety": ["repr.pull_safety=false"],
    "no_route_no_pull_safety": ["repr.route=false", "repr.pull_safety=false"],
    "paper_table1": ["experiment=paper_table1"],
    "recordings": ["experiment=recordings"],
    "world": ["repr=world"],
    "egocentric": ["repr=egocentric"],
    "pixel": ["repr=pixel"],
    "eval_human_follow_5": ["human.follow_steps=5"],  # the evaluation's human: the data's addresses stay
    # moved in session 23: the pull flags simulate this human now, not the default rules
    "collect_human_follow_5": ["collect_human.follow_steps=5"],
    "collect_env_paper": ["env@collect_env=paper"],
    "eval_env_recordings": ["env=recordings"],  # the evaluation's env: the data's addresses stay
}


def fake_sha(name: str) -> str:
    """A checkpoint's sha256 stand-in: evaluation results are addressed by the checkpoints' bytes,
    which this test does not make; fixed, so the rest of the results' address is pinned."""
    return keys.digest(f"checkpoint of {name}", 64)


def addresses(overrides: list[str], root: Path) -> dict[str, str]:
    """What ``guidepipe all <overrides>`` addresses under ``root``, as paths relative to it."""
    cfg = compose("all", [f"paths.root={root}", "tracking=none", *overrides])

    def rel(path: Path) -> str:
        return Path(path).relative_to(root).as_posix()

    out = {
        "raw": rel(keys.raw_dir(cfg)),
        "raw_config_hash": keys.digest(raw_config(cfg)),  # the manifest's: another hash collects again
        "processed": rel(keys.processed_dir(cfg)),
    }
    for name in cfg.pipeline.models:
        out[f"checkpoint {name}"] = rel(checkpoint_dir(with_model(cfg, name)))
    agents = [*cfg.pipeline.evaluate_agents, *cfg.pipeline.models]  # what `all` evaluates
    shas = {name: fake_sha(name) for name in cfg.pipeline.models}
    out["evaluate_cache"] = rel(cache_dir(cfg, dict.fromkeys(agents), shas))
    return out


def table(root: Path, cases=CASES) -> dict[str, dict[str, str]]:
    return {case: addresses(overrides, root) for case, overrides in cases.items()}


GOLDEN = {
    "default": {
        "raw": "data/raw/scripted",
        "raw_config_hash": "8fcf441121c0",
        "processed": "data/processed/scripted-lidar-59f4068a77d2",
        "checkpoint bc": "outputs/checkpoints/bc-lidar-6915d47f9aa4",
        "checkpoint afbc-128": "outputs/checkpoints/afbc-w128-lidar-d162d3f690b7",
        "checkpoint afbc-256": "outputs/checkpoints/afbc-w256-lidar-e05b26e6ecf5",
        "checkpoint afbc-512": "outputs/checkpoints/afbc-w512-lidar-873c5ab78a85",
        "evaluate_cache": "outputs/evaluate/cache/641191659b04",
    },
    "no_pull_safety": {
        "raw": "data/raw/scripted",
        "raw_config_hash": "8fcf441121c0",
        "processed": "data/processed/scripted-lidar-46502d89107c",
        "checkpoint bc": "outputs/checkpoints/bc-lidar-9e1c40b96ba1",
        "checkpoint afbc-128": "outputs/checkpoints/afbc-w128-lidar-a76a4e9e6212",
        "checkpoint afbc-256": "outputs/checkpoints/afbc-w256-lidar-f70658b88661",
        "checkpoint afbc-512": "outputs/checkpoints/afbc-w512-lidar-f089950b5e3f",
        "evaluate_cache": "outputs/evaluate/cache/641191659b04",
    },
    "no_route_no_pull_safety": {
        "raw": "data/raw/scripted",
        "raw_config_hash": "8fcf441121c0",
        "processed": "data/processed/scripted-lidar-c4224e5bbe13",
        "checkpoint bc": "outputs/checkpoints/bc-lidar-b67647ad5d80",
        "checkpoint afbc-128": "outputs/checkpoints/afbc-w128-lidar-7108d7001e7d",
        "checkpoint afbc-256": "outputs/checkpoints/afbc-w256-lidar-35ec41f1a72e",
        "checkpoint afbc-512": "outputs/checkpoints/afbc-w512-lidar-015ab846308e",
        "evaluate_cache": "outputs/evaluate/cache/641191659b04",
    },
    "paper_table1": {
        "raw": "data/raw/scripted",
        "raw_config_hash": "8fcf441121c0",
        "processed": "data/processed/scripted-lidar-c4224e5bbe13",
        "checkpoint bc": "outputs/checkpoints/bc-lidar-b67647ad5d80",
        "checkpoint afbc-128": "outputs/checkpoints/afbc-w128-lidar-7108d7001e7d",
        "checkpoint afbc-256": "outputs/checkpoints/afbc-w256-lidar-35ec41f1a72e",
        "checkpoint afbc-512": "outputs/checkpoints/afbc-w512-lidar-015ab846308e",
        "evaluate_cache": "outputs/evaluate/cache/58d875818629",
    },
    "recordings": {
        "raw": "data/raw/human-human-smallmap",
        "raw_config_hash": "e53e835fb510",
        "processed": "data/processed/human-human-smallmap-lidar-a4a5d3cf5c77",
        "checkpoint bc": "outputs/checkpoints/bc-lidar-095c366e7bd6",
        "checkpoint afbc-128": "outputs/checkpoints/afbc-w128-lidar-c378928df723",
        "checkpoint afbc-256": "outputs/checkpoints/afbc-w256-lidar-30adf22de679",
        "checkpoint afbc-512": "outputs/checkpoints/afbc-w512-lidar-8173654f43e7",
        "evaluate_cache": "outputs/evaluate/cache/641191659b04",
    },
    "world": {
        "raw": "data/raw/scripted",
        "raw_config_hash": "8fcf441121c0",
        "processed": "data/processed/scripted-world-fa8e5618cfa8",
        "checkpoint bc": "outputs/checkpoints/bc-world-de8502d610cb",
        "checkpoint afbc-128": "outputs/checkpoints/afbc-w128-world-866028d7ef85",
        "checkpoint afbc-256": "outputs/checkpoints/afbc-w256-world-8dda7a14ee71",
        "checkpoint afbc-512": "outputs/checkpoints/afbc-w512-world-9594d0eddf2b",
        "evaluate_cache": "outputs/evaluate/cache/641191659b04",
    },
    "egocentric": {
        "raw": "data/raw/scripted",
        "raw_config_hash": "8fcf441121c0",
        "processed": "data/processed/scripted-egocentric-7fb84556370c",
        "checkpoint bc": "outputs/checkpoints/bc-egocentric-52188ac4a815",
        "checkpoint afbc-128": "outputs/checkpoints/afbc-w128-egocentric-6594c7423aa3",
        "checkpoint afbc-256": "outputs/checkpoints/afbc-w256-egocentric-e3338641a85a",
        "checkpoint afbc-512": "outputs/checkpoints/afbc-w512-egocentric-e68e74008e7a",
        "evaluate_cache": "outputs/evaluate/cache/641191659b04",
    },
    "pixel": {
        "raw": "data/raw/scripted",
        "raw_config_hash": "8fcf441121c0",
        "processed": "data/processed/scripted-pixel-bba80bf4027e",
        "checkpoint bc": "outputs/checkpoints/bc-pixel-c3c069f4f105",
        "checkpoint afbc-128": "outputs/checkpoints/afbc-w128-pixel-5933a54bd0ab",
        "checkpoint afbc-256": "outputs/checkpoints/afbc-w256-pixel-eb00f821aac1",
        "checkpoint afbc-512": "outputs/checkpoints/afbc-w512-pixel-4ea0255ba99c",
        "evaluate_cache": "outputs/evaluate/cache/641191659b04",
    },
    "eval_human_follow_5": {
        "raw": "data/raw/scripted",
        "raw_config_hash": "8fcf441121c0",
        "processed": "data/processed/scripted-lidar-59f4068a77d2",
        "checkpoint bc": "outputs/checkpoints/bc-lidar-6915d47f9aa4",
        "checkpoint afbc-128": "outputs/checkpoints/afbc-w128-lidar-d162d3f690b7",
        "checkpoint afbc-256": "outputs/checkpoints/afbc-w256-lidar-e05b26e6ecf5",
        "checkpoint afbc-512": "outputs/checkpoints/afbc-w512-lidar-873c5ab78a85",
        "evaluate_cache": "outputs/evaluate/cache/c7911be0a6d3",
    },
    "collect_human_follow_5": {
        "raw": "data/raw/scripted",
        "raw_config_hash": "4125a2c22355",
        "processed": "data/processed/scripted-lidar-64982116c7fd",
        "checkpoint bc": "outputs/checkpoints/bc-lidar-a34613f3ccf9",
        "checkpoint afbc-128": "outputs/checkpoints/afbc-w128-lidar-83f695b447a4",
        "checkpoint afbc-256": "outputs/checkpoints/afbc-w256-lidar-9130697f08ef",
        "checkpoint afbc-512": "outputs/checkpoints/afbc-w512-lidar-b3ff9dcb720a",
        "evaluate_cache": "outputs/evaluate/cache/641191659b04",
    },
    "collect_env_paper": {
        "raw": "data/raw/scripted",
        "raw_config_hash": "bf8478f00ba8",
        "processed": "data/processed/scripted-lidar-c02f1ecec204",
        "checkpoint bc": "outputs/checkpoints/bc-lidar-2a1db0d64fe7",
        "checkpoint afbc-128": "outputs/checkpoints/afbc-w128-lidar-696e5e5a5a85",
        "checkpoint afbc-256": "outputs/checkpoints/afbc-w256-lidar-aedd05551f73",
        "checkpoint afbc-512": "outputs/checkpoints/afbc-w512-lidar-c0557bc86cfa",
        "evaluate_cache": "outputs/evaluate/cache/641191659b04",
    },
    "eval_env_recordings": {
        "raw": "data/raw/scripted",
        "raw_config_hash": "8fcf441121c0",
        "processed": "data/processed/scripted-lidar-59f4068a77d2",
        "checkpoint bc": "outputs/checkpoints/bc-lidar-6915d47f9aa4",
        "checkpoint afbc-128": "outputs/checkpoints/afbc-w128-lidar-d162d3f690b7",
        "checkpoint afbc-256": "outputs/checkpoints/afbc-w256-lidar-e05b26e6ecf5",
        "checkpoint afbc-512": "outputs/checkpoints/afbc-w512-lidar-873c5ab78a85",
        "evaluate_cache": "outputs/evaluate/cache/e487340076d8",
    },
}


def render(found: dict[str, dict[str, str]]) -> str:
    """``GOLDEN = {...}`` of ``found``, as ruff formats it (so a paste is lint-clean)."""
    lines = ["GOLDEN = {"]
    for case, entry in found.items():
        lines.append(f"    {json.dumps(case)}: {{")
        lines += [f"        {json.dumps(key)}: {json.dumps(value)}," for key, value in entry.items()]
        lines.append("    },")
    return "\n".join([*lines, "}"])


def moved(found: dict, golden: dict = GOLDEN) -> str:
    """The entries that differ from GOLDEN, and where the whole new table is."""
    lines = [
        f"  {case} {key}: {golden.get(case, {}).get(key)} -> {value}"
        for case, entry in found.items()
        for key, value in entry.items()
        if golden.get(case, {}).get(key) != value
    ]
    lines += [f"  {case}: no longer computed" for case in golden.keys() - found.keys()]
    return (
        "addresses moved (see this file's docstring: a bug, or a deliberate change to announce):\n"
        + "\n".join(lines)
        + "\n\nthe whole new table is printed under 'Captured stdout call', to paste over GOLDEN "
        "if the change is deliberate."
    )


def test_the_addresses_of_known_configs_are_the_committed_ones(tmp_path):
    found = table(tmp_path)
    if found != GOLDEN:
        print(render(found))  # pytest shows it without its assertion prefixes: one copy
    assert found == GOLDEN, moved(found)


# scripted games, and imported ones (whose folder is part of the address, spelt as under paths.shared)
MACHINE_CASES = {case: CASES[case] for case in ("default", "recordings")}
MACHINES = [
    "deep_root",
    "symlinked_root",
    "relative_root",
    "other_cwd",
    "omp_threads",
    "ci",
    "absolute_shared",
]


@pytest.mark.parametrize("machine", MACHINES)
def test_the_addresses_do_not_depend_on_the_machine(tmp_path, monkeypatch, machine):
    """The same config names the same data and models wherever the checkout is, whatever the current
    folder, the thread settings, CI or the spelling of paths.shared."""
    root = tmp_path / "some" / "other" / "checkout"
    root.mkdir(parents=True)
    cases = MACHINE_CASES
    if machine == "relative_root":  # paths.root=. (the default) from inside the checkout
        monkeypatch.chdir(root)
        root = Path(".")
    elif machine == "symlinked_root":
        (tmp_path / "link").symlink_to(root, target_is_directory=True)
        root = tmp_path / "link"
    elif machine == "other_cwd":
        monkeypatch.chdir(tmp_path)
    elif machine == "absolute_shared":  # the default ../shared spelt as an absolute folder
        shared = os.path.realpath(root / ".." / "shared")
        cases = {case: [*o, f"paths.shared={shared}"] for case, o in cases.items()}
    elif machine == "omp_threads":
        monkeypatch.setenv("OMP_NUM_THREADS", "7")
    elif machine == "ci":
        monkeypatch.setenv("CI", "true")
    found = {case: addresses(o, root) for case, o in cases.items()}
    assert found == {case: GOLDEN[case] for case in MACHINE_CASES}, moved(found)


if __name__ == "__main__":  # print the table of the current code, to paste over GOLDEN
    import tempfile

    with tempfile.TemporaryDirectory() as folder:
        print(render(table(Path(folder))))
