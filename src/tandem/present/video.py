"""A video of a MuJoCo run, rendered offscreen (``MUJOCO_GL=egl`` where there is no display).

Frames are the logged ``qpos`` (the loop keeps one every frame period); each is drawn by
``mujoco.Renderer`` from the scene's ``overview`` camera after ``mj_forward``. The MP4 is
encoded by the ffmpeg binary that the ``imageio-ffmpeg`` package ships; without it the
video is an animated GIF (Pillow). Nothing is downloaded.
"""

from __future__ import annotations

import math
import os
import subprocess
import time
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path

import numpy as np

from tandem._checks import FloatArray
from tandem.errors import OutOfTimeError, TandemError

__all__ = ["MAX_GIF_FRAMES", "VIDEO_FILES", "render_frames", "write_video"]

WIDTH, HEIGHT = 640, 360  # [px]
MAX_GIF_FRAMES = 300
VIDEO_FILES = ("video.mp4", "video.gif")
"""The names a video may have: H.264 with an encoder, a GIF without."""
"""A GIF (no encoder) keeps at most this many frames, evenly spaced: it is held in memory."""


def render_frames(
    model: object,
    frames: Sequence[FloatArray],
    *,
    camera: str = "overview",
    deadline: float = math.inf,
) -> Iterator[np.ndarray]:
    """RGB images (H × W × 3, uint8) of the scene at each logged ``qpos``, one at a time
    (a 12 s video is 250 MB of images: they are streamed to the encoder, never all held).
    Raises :class:`~tandem.errors.OutOfTimeError` once ``time.perf_counter()`` passes
    ``deadline``."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    import mujoco

    data = mujoco.MjData(model)
    try:
        renderer = mujoco.Renderer(model, height=HEIGHT, width=WIDTH)
    except Exception as exc:  # no GL context of any kind on this machine
        raise TandemError(f"cannot render offscreen ({exc}); set MUJOCO_GL=egl or osmesa") from exc
    try:
        for k, qpos in enumerate(frames):
            if time.perf_counter() > deadline:
                raise OutOfTimeError(f"out of time after {k} of {len(frames)} frames")
            data.qpos[:] = qpos
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera=camera)
            flags = renderer.scene.flags  # software GL: shadows and reflections cost 4x
            flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
            flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
            yield renderer.render()
    finally:
        renderer.close()


def _ffmpeg() -> str | None:
    try:
        import imageio_ffmpeg
    except ImportError:
        return None
    try:
        return str(imageio_ffmpeg.get_ffmpeg_exe())
    except RuntimeError:
        return None


def write_video(
    model: object,
    frames: Sequence[FloatArray],
    folder: Path,
    fps: float,
    *,
    deadline: float = math.inf,
) -> Path:
    """Render ``frames`` (logged ``qpos``) and encode them as ``video.mp4`` (H.264) in
    ``folder``, streaming each image into the encoder; ``video.gif`` without an encoder
    (at most :data:`MAX_GIF_FRAMES` frames). Returns the path written. Past ``deadline``
    (a ``time.perf_counter()`` value) it stops, removes the partial file and raises
    :class:`~tandem.errors.OutOfTimeError`."""
    if not frames:
        raise TandemError("no frames to encode")
    exe = _ffmpeg()
    if exe is not None:
        path = folder / VIDEO_FILES[0]
        command = [
            exe, "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24",
            "-s", f"{WIDTH}x{HEIGHT}", "-r", f"{fps:g}", "-i", "-",
            "-c:v", "libx264", "-pix_fmt", "yuv420p", "-movflags", "+faststart", str(path),
        ]  # fmt: skip
        try:
            if _encode(command, render_frames(model, frames, deadline=deadline)):
                return path
        except BaseException:
            path.unlink(missing_ok=True)  # no partial video is left behind
            raise
        path.unlink(missing_ok=True)
    from PIL import Image

    step = max(1, -(-len(frames) // MAX_GIF_FRAMES))
    images = render_frames(model, frames[::step], deadline=deadline)
    pictures = [Image.fromarray(i) for i in images]
    path = folder / VIDEO_FILES[1]
    pictures[0].save(
        path, save_all=True, append_images=pictures[1:], duration=int(1000 * step / fps), loop=0
    )
    return path


def _encode(command: list[str], images: Iterable[np.ndarray]) -> bool:
    """Pipe the images into ffmpeg; whether it wrote the file. Anything that stops the
    rendering (an error, Ctrl-C, a signal turned into an exception, the wall budget)
    kills ffmpeg before it is passed on: no encoder outlives the run."""
    with subprocess.Popen(
        command, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
    ) as process:
        assert process.stdin is not None
        try:
            for image in images:
                process.stdin.write(image.tobytes())
            process.stdin.close()
        except BrokenPipeError:
            pass
        except BaseException:
            process.kill()
            process.wait()
            raise
        process.wait()
        return process.returncode == 0
