"""The run's video: rendered offscreen, streamed into the encoder, or a bounded GIF."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from tandem.present import video


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><light pos="0 0 2"/><camera name="overview" pos="0 -1 0.5" '
        'xyaxes="1 0 0 0 0.5 1"/><body><freejoint/><geom type="box" size="0.1 0.1 0.1"/>'
        "</body></worldbody></mujoco>"
    )


def _frames(model: mujoco.MjModel, count: int) -> list[np.ndarray]:
    frames = []
    for k in range(count):
        qpos = model.qpos0.copy()
        qpos[2] = 0.01 * k
        frames.append(qpos)
    return frames


def test_mp4_holds_every_frame(model: mujoco.MjModel, tmp_path: Path) -> None:
    import imageio_ffmpeg

    path = video.write_video(model, _frames(model, 12), tmp_path, 30.0)
    assert path.name == "video.mp4"
    frames, seconds = imageio_ffmpeg.count_frames_and_secs(str(path))
    assert frames == 12
    assert seconds == pytest.approx(12 / 30.0, abs=0.05)


def test_without_an_encoder_a_bounded_gif(
    model: mujoco.MjModel, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from PIL import Image

    monkeypatch.setattr(video, "_ffmpeg", lambda: None)
    monkeypatch.setattr(video, "MAX_GIF_FRAMES", 5)
    path = video.write_video(model, _frames(model, 12), tmp_path, 30.0)
    assert path.name == "video.gif"
    with Image.open(path) as gif:
        assert gif.n_frames <= 5
        assert gif.size == (video.WIDTH, video.HEIGHT)


def test_no_frames_is_an_error(model: mujoco.MjModel, tmp_path: Path) -> None:
    with pytest.raises(video.TandemError, match="no frames"):
        video.write_video(model, [], tmp_path, 30.0)
