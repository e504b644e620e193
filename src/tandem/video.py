"""A video of a MuJoCo run, rendered offscreen (``MUJOCO_GL=egl`` where there is no display).

Frames are the logged ``qpos`` (the loop keeps one every frame period); each is drawn by
``mujoco.Renderer`` from the scene's ``overview`` camera after ``mj_forward``. The MP4 is
encoded by the ffmpeg binary that the ``imageio-ffmpeg`` package ships; without it the
video is an animated GIF (Pillow). Nothing is downloaded.
"""

from __future__ import annotations

import os
import subprocess
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from tandem._checks import FloatArray
from tandem.errors import TandemError

__all__ = ["render_frames", "write_video"]

WIDTH, HEIGHT = 640, 360  # [px]


def render_frames(
    model: object, frames: Sequence[FloatArray], *, camera: str = "overview"
) -> list[np.ndarray]:
    """RGB images (H × W × 3, uint8) of the scene at each logged ``qpos``."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    import mujoco

    data = mujoco.MjData(model)
    images = []
    try:
        renderer = mujoco.Renderer(model, height=HEIGHT, width=WIDTH)
    except Exception as exc:  # no GL context of any kind on this machine
        raise TandemError(f"cannot render offscreen ({exc}); set MUJOCO_GL=egl or osmesa") from exc
    try:
        for qpos in frames:
            data.qpos[:] = qpos
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera=camera)
            flags = renderer.scene.flags  # software GL: shadows and reflections cost 4x
            flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
            flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
            images.append(renderer.render().copy())
    finally:
        renderer.close()
    return images


def _ffmpeg() -> str | None:
    try:
        import imageio_ffmpeg
    except ImportError:
        return None
    try:
        return str(imageio_ffmpeg.get_ffmpeg_exe())
    except RuntimeError:
        return None


def write_video(images: Sequence[np.ndarray], folder: Path, fps: float) -> Path:
    """Encode ``images`` as ``video.mp4`` (H.264) in ``folder``, or ``video.gif`` without
    an encoder. Returns the path written."""
    if not images:
        raise TandemError("no frames to encode")
    height, width = images[0].shape[:2]
    exe = _ffmpeg()
    if exe is not None:
        path = folder / "video.mp4"
        command = [
            exe, "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24",
            "-s", f"{width}x{height}", "-r", f"{fps:g}", "-i", "-",
            "-c:v", "libx264", "-pix_fmt", "yuv420p", "-movflags", "+faststart", str(path),
        ]  # fmt: skip
        done = subprocess.run(
            command, input=b"".join(i.tobytes() for i in images), check=False, capture_output=True
        )
        if done.returncode == 0:
            return path
    from PIL import Image

    path = folder / "video.gif"
    pictures = [Image.fromarray(i) for i in images]
    pictures[0].save(
        path, save_all=True, append_images=pictures[1:], duration=int(1000 / fps), loop=0
    )
    return path
