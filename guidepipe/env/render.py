"""Top-down RGB renderer in plain numpy, and atomic GIF writing.

A pixel takes the colour of the topmost shape containing its centre; shapes are drawn in this
order: white floor, goal region (disc of ``goal_radius``), obstacles, goal centre, leash, robot,
human (on top, since at reset both players stand on one spot). Discs and lines are never thinner
than about a pixel, so players stay visible in small renders. Everything is vectorized over the
batch with coordinate grids; only the obstacle slots are looped over. No I/O except ``write_gif`` and
``write_indexed_gif``.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from guidepipe.env.params import EnvParams, State

FLOOR = (255, 255, 255)
OBSTACLE = (70, 70, 70)
GOAL_REGION = (185, 235, 185)
GOAL_CENTRE = (20, 140, 20)
LEASH = (90, 140, 235)
ROBOT = (220, 30, 30)
HUMAN = (20, 40, 200)
GOAL_CENTRE_RADIUS = 2.0  # map units
CHUNK_PIXELS = 1 << 18  # pixels per pass over the batch, to keep the float masks in cache


def _disc(gx: np.ndarray, gy: np.ndarray, centre: np.ndarray, radius: float) -> np.ndarray:
    """(B,H,W) mask of pixel centres within ``radius`` of ``centre`` (B,2)."""
    dx2 = (gx[None, None, :] - centre[:, 0, None, None]) ** 2
    dy2 = (gy[None, :, None] - centre[:, 1, None, None]) ** 2
    return dx2 + dy2 <= radius * radius


def _rect(gx: np.ndarray, gy: np.ndarray, rect: np.ndarray) -> np.ndarray:
    """(B,H,W) mask of pixel centres inside rectangles ``rect`` (B,4) = x, y, w, h."""
    x, y, w, h = (rect[:, i, None, None] for i in range(4))
    in_x = (gx[None, None, :] >= x) & (gx[None, None, :] <= x + w)
    in_y = (gy[None, :, None] >= y) & (gy[None, :, None] <= y + h)
    return in_x & in_y


def _segment(gx: np.ndarray, gy: np.ndarray, a: np.ndarray, b: np.ndarray, half_width: float) -> np.ndarray:
    """(B,H,W) mask of pixel centres within ``half_width`` of the line a->b between its end points.

    The round end caps are left out: the players' discs cover them.
    """
    d = b - a
    length2 = d[:, 0] ** 2 + d[:, 1] ** 2
    d[length2 < 1e-12] = (1e-6, 0.0)  # players on one spot: an empty segment, not the whole image
    length2 = np.maximum(length2, 1e-12)[:, None, None]
    dx, dy = d[:, 0, None, None], d[:, 1, None, None]
    px = gx[None, None, :] - a[:, 0, None, None]
    py = gy[None, :, None] - a[:, 1, None, None]
    cross = px * dy - py * dx  # |cross| / length is the distance to the line
    near = np.abs(cross, out=cross) <= half_width * np.sqrt(length2)
    along = px * dx + py * dy
    return near & (along >= 0) & (along <= length2)


LAYERS = ("floor", "goal_region", "obstacle", "goal_centre", "leash", "robot", "human")
PALETTE = np.array([FLOOR, GOAL_REGION, OBSTACLE, GOAL_CENTRE, LEASH, ROBOT, HUMAN], dtype=np.uint8)


def render_labels(params: EnvParams, state: State, width: int, height: int) -> np.ndarray:
    """(B, height, width) uint8 index into ``LAYERS`` of the topmost shape at each pixel centre."""
    scale_x, scale_y = width / params.width, height / params.height
    # World coordinates of the pixel centres.
    gx = ((np.arange(width) + 0.5) / scale_x).astype(np.float32)
    gy = ((np.arange(height) + 0.5) / scale_y).astype(np.float32)
    pixel = max(1.0 / scale_x, 1.0 / scale_y)  # map units per pixel
    arrays = [
        np.asarray(getattr(state, key), dtype=np.float32) for key in ("robot", "human", "goal", "obstacles")
    ]
    mask = np.asarray(state.obstacle_mask, dtype=bool)
    labels = np.zeros((mask.shape[0], height, width), dtype=np.uint8)
    chunk = max(1, CHUNK_PIXELS // (width * height))
    for s in range(0, mask.shape[0], chunk):
        robot, human, goal, rects = (a[s : s + chunk] for a in arrays)
        _draw(params, gx, gy, pixel, robot, human, goal, rects, mask[s : s + chunk], labels[s : s + chunk])
    return labels


def _paint(labels: np.ndarray, mask: np.ndarray, layer: int) -> None:
    """Layers are numbered bottom to top, so the topmost shape is the largest label (max is fast)."""
    np.maximum(labels, mask.view(np.uint8) * np.uint8(layer), out=labels)


def _draw(params, gx, gy, pixel, robot, human, goal, rects, mask, labels) -> None:
    """Paint the layers of one chunk of states into ``labels`` in place."""
    _paint(labels, _disc(gx, gy, goal, params.goal_radius), 1)
    for k in range(rects.shape[1]):
        _paint(labels, _rect(gx, gy, rects[:, k]) & mask[:, k, None, None], 2)
    _paint(labels, _disc(gx, gy, goal, max(GOAL_CENTRE_RADIUS, 0.5 * pixel)), 3)
    _paint(labels, _segment(gx, gy, robot, human, max(0.5, 0.5 * pixel)), 4)
    player = max(params.radius, 0.75 * pixel)
    _paint(labels, _disc(gx, gy, robot, player), 5)
    _paint(labels, _disc(gx, gy, human, player), 6)


def render_batch(params: EnvParams, state: State, width: int, height: int) -> np.ndarray:
    """(B, height, width, 3) uint8 top-down images of every state in the batch."""
    return np.take(PALETTE, render_labels(params, state, width, height), axis=0)


def _take(state: State, index: int) -> State:
    """The one-game batch of ``state`` at ``index``."""
    if not -state.batch_size <= index < state.batch_size:
        raise IndexError(f"index {index} out of range for a batch of {state.batch_size}")
    index = index % state.batch_size
    return state.take(slice(index, index + 1))


def render(params: EnvParams, state: State, index: int = 0, scale: float = 1.0) -> np.ndarray:
    """(H, W, 3) uint8 image of game ``index`` at ``scale`` pixels per map unit (H = height * scale)."""
    width = max(1, round(params.width * scale))
    height = max(1, round(params.height * scale))
    return render_batch(params, _take(state, index), width, height)[0]


def _palette_indices(stack: np.ndarray, palette: np.ndarray) -> np.ndarray | None:
    """(N,H,W) indices into ``palette`` of every pixel of ``stack``, or None if a colour is not in it."""
    keys = (stack[..., 0].astype(np.int32) << 16) | (stack[..., 1].astype(np.int32) << 8) | stack[..., 2]
    pal = (palette[:, 0].astype(np.int32) << 16) | (palette[:, 1].astype(np.int32) << 8) | palette[:, 2]
    order = np.argsort(pal)
    pos = np.minimum(np.searchsorted(pal[order], keys), len(pal) - 1)
    if not np.array_equal(pal[order][pos], keys):
        return None
    return order[pos].astype(np.uint8)


def write_gif(frames: list[np.ndarray], path: str | os.PathLike, fps: float = 15) -> Path:
    """Write ``frames`` ((H,W,3) uint8, all one size) as a looping GIF, atomically (tmp file, then rename).

    Frames drawn in the renderer's ``PALETTE`` are written as palette images directly; other frames
    go through imageio, whose per-frame colour quantisation took ~0.7 s per episode GIF.
    """
    import imageio.v3 as iio  # only this function does I/O

    if not frames:
        raise ValueError("write_gif needs at least one frame")
    stack = np.stack([np.asarray(frame, dtype=np.uint8) for frame in frames])
    if stack.ndim != 4 or stack.shape[-1] != 3:
        raise ValueError(f"frames must be (H,W,3) images, got a stack of shape {stack.shape}")
    indices = _palette_indices(stack, PALETTE)
    if indices is not None:
        return write_indexed_gif(indices, PALETTE, path, fps)
    with _atomic_file(path) as tmp:
        iio.imwrite(tmp, stack, extension=".gif", duration=1000.0 / fps, loop=0)
    return Path(path)


@contextmanager
def _atomic_file(path: str | os.PathLike) -> Iterator[Path]:
    """A temporary sibling of ``path`` to write, renamed onto ``path`` on success, removed otherwise."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_indexed_gif(
    indices: np.ndarray, palette: np.ndarray, path: str | os.PathLike, fps: float = 15
) -> Path:
    """Write (N,H,W) uint8 ``indices`` into ``palette`` ((P,3), P <= 256) as a looping GIF, atomically.

    No colour quantisation: ``render_labels`` frames go straight in with ``PALETTE``.
    """
    from PIL import Image  # only this function does I/O

    indices = np.asarray(indices, dtype=np.uint8)
    if indices.ndim != 3 or len(indices) == 0:
        raise ValueError(f"indices must be a non-empty (N,H,W) stack, got shape {indices.shape}")
    flat = np.asarray(palette, dtype=np.uint8).reshape(-1).tolist()
    images = [Image.fromarray(frame, mode="P") for frame in indices]
    for image in images:
        image.putpalette(flat)
    with _atomic_file(path) as tmp:
        images[0].save(
            tmp, format="GIF", save_all=True, append_images=images[1:],
            duration=round(1000.0 / fps), loop=0, optimize=False,
        )  # fmt: skip
    return Path(path)
