"""Videos of replayed episodes (`stlc enjoy --video FILE`): frames rendered off-screen
(`stlc.envs.make(..., render=True)`), each captioned with its episode and step, written
as a GIF (Pillow) or an MP4 (OpenCV's FFmpeg writer, `cv2`, which the pinned stack has
as robosuite's dependency).

The caption also keeps every frame distinct: a GIF writer merges identical consecutive
frames (an agent standing still), and a video of N samples then has fewer frames."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

__all__ = ["FORMATS", "FrameRecorder", "VideoError", "check_path", "write"]

FORMATS = (".gif", ".mp4")


class VideoError(ValueError):
    """A video that cannot be written as asked; the message is one line."""


def check_path(path: str | Path) -> str:
    """The format of `path` (".gif" / ".mp4"), after checking that it can be written:
    before any episode runs, not after."""
    from .writable import check_file

    path = Path(path)
    ext = path.suffix.lower()
    if ext not in FORMATS:
        shown = f"`{path.suffix}`" if path.suffix else "none"
        raise VideoError(f"--video {path}: unknown extension ({shown}); write a .gif or an .mp4")
    check_file(path, "--video")
    if ext == ".mp4":
        try:
            import cv2  # noqa: F401
        except ModuleNotFoundError:
            raise VideoError(
                f"--video {path}: writing .mp4 needs OpenCV (cv2, installed with the robosuite "
                "environments); write a .gif instead"
            ) from None
    return ext


class FrameRecorder(gym.Wrapper[Any, Any, Any, Any]):
    """Keeps `env.render()` of every reset and step, captioned "episode e · step k"."""

    def __init__(self, env: gym.Env[Any, Any]) -> None:
        super().__init__(env)
        self.frames: list[np.ndarray] = []
        self.episode = 0
        self._step = 0

    def _grab(self) -> None:
        try:
            frame = self.env.render()
        except Exception as e:
            raise VideoError(_render_failure(self.env, e)) from None
        if frame is None:
            raise VideoError(
                "the environment rendered no frame (it was not built with render_mode='rgb_array')"
            )
        self.frames.append(caption(np.asarray(frame), f"episode {self.episode} · step {self._step}"))

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        out = self.env.reset(**kwargs)
        self.episode += 1
        self._step = 0
        self._grab()
        return out

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict[str, Any]]:
        out = self.env.step(action)
        self._step += 1
        self._grab()
        return out


def _render_failure(env: Any, e: BaseException) -> str:
    why = " ".join(str(e).split()) or type(e).__name__
    kind = getattr(getattr(env, "env_spec", None), "kind", "")
    if kind == "robosuite":
        gl = os.environ.get("MUJOCO_GL", "unset")
        return (
            f"robosuite could not render off-screen (MUJOCO_GL={gl}): {why}; MuJoCo needs a headless "
            "OpenGL: MUJOCO_GL=egl (libEGL) or MUJOCO_GL=osmesa (libOSMesa)"
        )
    return f"the environment could not render a frame: {why}"


def caption(frame: np.ndarray, text: str) -> np.ndarray:
    """`frame` (H, W, 3 uint8) with `text` in a dark box at the top left."""
    from PIL import Image, ImageDraw

    img = Image.fromarray(np.ascontiguousarray(frame[..., :3]).astype(np.uint8))
    draw = ImageDraw.Draw(img)
    box = draw.textbbox((4, 2), text)
    draw.rectangle((box[0] - 3, box[1] - 2, box[2] + 3, box[3] + 2), fill=(0, 0, 0))
    draw.text((4, 2), text, fill=(255, 255, 255))
    return np.asarray(img)


def fps_of(env: Any) -> float:
    """Frames per second: the env's `render_fps`, else one frame per sample period."""
    fps = (getattr(env, "metadata", None) or {}).get("render_fps")
    if fps:
        return float(fps)
    period = getattr(env, "sample_period", None)
    return 1.0 / float(period) if period else 4.0


def write(path: str | Path, frames: Sequence[np.ndarray], fps: float) -> None:
    """Write `frames` to `path` (its extension says how), replacing it atomically."""
    from .episode import write_atomic

    path = Path(path)
    if not frames:
        raise VideoError(f"--video {path}: no frames to write")
    if path.suffix.lower() == ".gif":
        from PIL import Image

        images = [Image.fromarray(f) for f in frames]
        # GIF durations are in whole milliseconds (most viewers round to 10 ms).
        ms = max(10, round(1000.0 / fps))
        write_atomic(
            path,
            lambda f: images[0].save(
                f, format="GIF", save_all=True, append_images=images[1:], duration=ms, loop=0
            ),
        )
        return
    import cv2

    h, w = frames[0].shape[:2]
    from .episode import _umask

    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".mp4")
    os.fchmod(fd, 0o666 & ~_umask())  # as any other file gets, not mkstemp's 0600
    os.close(fd)
    try:
        out = cv2.VideoWriter(tmp, cv2.VideoWriter.fourcc(*"mp4v"), float(fps), (w, h))
        if not out.isOpened():
            raise VideoError(f"--video {path}: OpenCV cannot open an MP4 writer here; write a .gif instead")
        for f in frames:
            out.write(cv2.cvtColor(np.ascontiguousarray(f), cv2.COLOR_RGB2BGR))
        out.release()
        os.replace(tmp, path)
    finally:
        Path(tmp).unlink(missing_ok=True)
