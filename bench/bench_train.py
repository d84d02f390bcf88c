"""Training throughput (DESIGN.md section 9: BC at least 150 updates/s for a 1082-512-256-5 MLP at
batch 256 on both cores; a plain torch loop manages about 190 here, the matmul peak about 230).

Random lidar-sized data (20,000 rows x 1082 float32 features, 10% validation), the default model
configs (policy 512-256; AFBC critic width 256, exp filter). Figures are the best of a few epochs,
since the machine is shared; a bare torch loop on the same network is measured alongside, so the
trainer's own overhead can be read off even when the machine is busy. If the default lidar dataset
has been preprocessed, seconds per epoch on it are reported too.
Run alone: ``PYTHONPATH=. .venv/bin/python bench/bench_train.py``.
"""

from __future__ import annotations

import os
import tempfile
import time

import numpy as np
import torch
from omegaconf import OmegaConf

from guidepipe.algos.networks import make_policy
from guidepipe.algos.train_data import TrainData
from guidepipe.algos.trainer import Trainer
from guidepipe.config import ModelConfig, TrainConfig

ROWS, FEATURES, BATCH, EPOCHS = 20_000, 1082, 256, 3
THREADS = min(2, len(os.sched_getaffinity(0)))


def random_data(rows: int = ROWS, features: int = FEATURES, seed: int = 0) -> TrainData:
    rng = np.random.default_rng(seed)
    nxt = np.arange(1, rows + 1)
    nxt[99::100] = -1  # episodes of 100 steps
    val = np.zeros(rows, bool)
    val[: rows // 10] = True
    return TrainData(
        obs=rng.random((rows, features), dtype=np.float32), actions=rng.integers(0, 5, rows),
        rewards=rng.normal(size=rows).astype(np.float32), terminal=nxt < 0, next_index=nxt,
        train_idx=np.flatnonzero(~val), val_idx=np.flatnonzero(val),
    )  # fmt: skip


def trainer_figures(data: TrainData, filt: str, epochs: int = EPOCHS) -> dict:
    """Best updates/s and seconds per (training) epoch over ``epochs`` epochs of the real trainer."""
    model = OmegaConf.structured(ModelConfig(filter=filt, name="bc" if filt == "none" else "afbc"))
    train = OmegaConf.structured(TrainConfig(epochs=epochs, batch_size=BATCH, patience=0, device="cpu"))
    trainer = Trainer(data, model, train, gamma=0.99)
    with tempfile.TemporaryDirectory() as tmp:
        history = trainer.fit(tmp).history
    best = max(history, key=lambda m: m["updates_per_s"])
    return {"updates_per_s": best["updates_per_s"], "epoch_seconds": best["epoch_seconds"]}


def plain_loop_updates_per_s(data: TrainData, updates: int = 60) -> float:
    """The same policy and batch in the simplest possible torch loop (reference, not the product)."""
    torch.manual_seed(0)
    net = make_policy((FEATURES,), [512, 256])
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)
    x, y = torch.from_numpy(np.array(data.obs)), torch.from_numpy(data.actions)
    best = 0.0
    for _ in range(2):
        start = time.perf_counter()
        for _ in range(updates):
            idx = torch.randint(0, len(x), (BATCH,))
            loss = torch.nn.functional.cross_entropy(net(x[idx]), y[idx])
            opt.zero_grad()
            loss.backward()
            opt.step()
        best = max(best, updates / (time.perf_counter() - start))
    return best


def lidar_dataset_epoch_seconds() -> dict:
    """Seconds per epoch on the default lidar dataset, if `guidepipe preprocess` has made it."""
    try:
        from guidepipe.cli import compose
        from guidepipe.data.keys import processed_dir
        from guidepipe.data.processed import read_processed

        cfg = compose("train", [])
        data = TrainData.from_processed(read_processed(processed_dir(cfg)))
    except Exception as err:  # no dataset yet: skip this figure
        print(f"default lidar dataset not available ({type(err).__name__}); run `guidepipe preprocess` first")
        return {}
    out = {"lidar_dataset_train_rows": len(data.train_idx)}
    for filt, name in (("none", "bc"), ("exp", "afbc")):
        out[f"{name}_lidar_dataset_epoch_seconds"] = round(
            trainer_figures(data, filt, epochs=2)["epoch_seconds"], 2
        )
        print(f"{name} on the default lidar dataset ({len(data.train_idx)} rows): "
              f"{out[f'{name}_lidar_dataset_epoch_seconds']:.2f} s per epoch")  # fmt: skip
    return out


def bench_train() -> dict:
    previous = torch.get_num_threads()
    torch.set_num_threads(THREADS)
    try:
        data = random_data()
        figures = {"threads": THREADS}
        for filt, name in (("none", "bc"), ("exp", "afbc")):
            got = trainer_figures(data, filt)
            figures[f"{name}_updates_per_s"] = round(got["updates_per_s"], 1)
            figures[f"{name}_epoch_seconds"] = round(got["epoch_seconds"], 2)
            print(f"{name}: {got['updates_per_s']:.0f} updates/s, {got['epoch_seconds']:.2f} s per epoch "
                  f"({len(data.train_idx)} rows, batch {BATCH}, {THREADS} threads)")  # fmt: skip
        figures["plain_torch_updates_per_s"] = round(plain_loop_updates_per_s(data), 1)
        print(f"plain torch loop, same network: {figures['plain_torch_updates_per_s']:.0f} updates/s")
        figures.update(lidar_dataset_epoch_seconds())
        figures["load_average_1min"] = round(os.getloadavg()[0], 2)  # other work on the machine
        print(f"load average (1 min) at the end: {figures['load_average_1min']} on {os.cpu_count()} cores")
        return figures
    finally:
        torch.set_num_threads(previous)


if __name__ == "__main__":
    bench_train()
