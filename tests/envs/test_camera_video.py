"""Video writer (MP4 H.264, GIF, PNG folder), composites and the top-down view."""

from __future__ import annotations

import subprocess

import imageio
import imageio_ffmpeg
import numpy as np
import pytest
from camera_support import EGO, straight_road, truth, vehicle

from envs.camera import TopDown, side_by_side, write_video
from envs.camera.topdown import EGO_RGB
from envs.errors import InputError


def _frames(count=6, width=34, height=20):  # noqa: ANN001, ANN202
    rng = np.random.default_rng(0)
    base = rng.integers(0, 256, size=(height, width, 3), dtype=np.uint8)
    return [np.roll(base, k, axis=1) for k in range(count)]


def test_mp4_is_h264_yuv420p_with_all_frames(tmp_path):
    frames = _frames(width=33, height=21)  # odd sizes are padded to even for yuv420p
    path = write_video(tmp_path / "clip.mp4", frames, fps=15)
    probe = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-i", str(path)], capture_output=True, text=True).stderr
    assert "h264" in probe and "yuv420p" in probe and "34x22" in probe and "15 fps" in probe
    with imageio.get_reader(path) as reader:
        decoded = [f for f in reader]
    assert len(decoded) == len(frames)


def test_gif_and_png_folder_round_trip(tmp_path):
    frames = _frames()
    gif = write_video(tmp_path / "clip.gif", frames, fps=10)
    assert len(imageio.mimread(gif)) == len(frames)
    folder = write_video(tmp_path / "frames", frames, fps=10)
    pngs = sorted(folder.glob("frame_*.png"))
    assert [p.name for p in pngs[:2]] == ["frame_00000.png", "frame_00001.png"] and len(pngs) == len(frames)
    assert np.array_equal(imageio.imread(pngs[3]), frames[3])  # lossless and RGB


def test_writer_rejects_bad_input(tmp_path):
    with pytest.raises(InputError):
        write_video(tmp_path / "clip.avi", _frames(), fps=10)
    with pytest.raises(ValueError):
        write_video(tmp_path / "mixed", [np.zeros((8, 8, 3), np.uint8), np.zeros((8, 9, 3), np.uint8)], fps=10)


def test_side_by_side_scales_panels_to_one_height():
    left = np.full((36, 64, 3), 10, np.uint8)
    right = np.full((72, 64, 3), 200, np.uint8)
    out = side_by_side([left, right], captions=("a", ""))
    assert out.shape == (36, 64 + 32, 3)
    assert (out[-1, 70:] == 200).all() and (out[-1, :60] == 10).all()


def test_topdown_uses_highway_env_road_and_draws_ego_at_the_centring_point():
    view = TopDown(straight_road(), 200, 100, scaling=5.0, centering=(0.3, 0.5))
    frame = view.render(truth(vehicle("lead", EGO.x_m + 10.0, EGO.y_m, rgb=(200, 30, 30), brake_light=True)))
    assert frame.shape == (100, 200, 3) and frame.std() > 5  # not black: SDL offscreen, never dummy
    assert tuple(frame[50, 60]) == EGO_RGB
    assert tuple(frame[50, 60 + 50]) == (200, 30, 30)  # 10 m ahead at 5 px/m
