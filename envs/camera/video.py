"""Write frame sequences as MP4 (H.264, plays in browsers), GIF, or a folder of PNGs, chosen by the path.

``path.mp4`` → H.264 in yuv420p with ``+faststart`` through the ffmpeg binary that imageio-ffmpeg ships (odd sizes
are padded to even, as yuv420p needs); ``path.gif`` → an animated GIF (Pillow, looping); any other path → a folder
of ``frame_00000.png``, ... Frames are uint8 H×W×3 RGB, all the same size.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from types import TracebackType
from typing import Any

import cv2
import numpy as np

from envs.errors import InputError

VIDEO_SUFFIXES = (".mp4", ".gif")


def video_kind(path: str | Path) -> str:
    """``"mp4"``, ``"gif"`` or ``"png"`` (a folder) for this output path."""
    suffix = Path(path).suffix.lower()
    if suffix in VIDEO_SUFFIXES:
        return suffix[1:]
    if suffix:
        raise InputError(f"unknown video format {suffix!r}: use .mp4, .gif or a folder for PNGs", field="--out")
    return "png"


class VideoWriter:
    """Streaming writer: ``with VideoWriter(path, fps) as out: out.append(frame)``.

    :param path: output file (``.mp4``, ``.gif``) or folder (PNG frames)
    :param fps: frame rate [Hz]
    """

    def __init__(self, path: str | Path, fps: float) -> None:
        if fps <= 0:
            raise InputError(f"must be > 0 (got {fps})", field="fps")
        self.path = Path(path)
        self.fps = float(fps)
        self.kind = video_kind(self.path)
        self.count = 0
        self._size: tuple[int, int] | None = None
        self._ffmpeg: Any = None  # imageio-ffmpeg's frame writer (a generator), started by the first frame
        self._gif: list[np.ndarray] = []
        if self.kind == "png":
            self.path.mkdir(parents=True, exist_ok=True)
        else:
            self.path.parent.mkdir(parents=True, exist_ok=True)

    def append(self, frame: np.ndarray) -> None:
        """Add one uint8 H×W×3 RGB frame."""
        if frame.dtype != np.uint8 or frame.ndim != 3 or frame.shape[2] != 3:
            raise ValueError(f"frames must be uint8 HxWx3 RGB, got {frame.dtype} {frame.shape}")
        height, width = frame.shape[:2]
        if self._size is None:
            self._size = (width, height)
        elif self._size != (width, height):
            raise ValueError(f"frame {self.count} is {width}x{height}, the first was {self._size[0]}x{self._size[1]}")
        if self.kind == "png":
            cv2.imwrite(str(self.path / f"frame_{self.count:05d}.png"), cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
        elif self.kind == "gif":
            self._gif.append(frame)
        else:
            self._mp4(frame)
        self.count += 1

    def _mp4(self, frame: np.ndarray) -> None:
        height, width = frame.shape[:2]
        pad_h, pad_w = height % 2, width % 2
        if pad_h or pad_w:
            frame = np.pad(frame, ((0, pad_h), (0, pad_w), (0, 0)), mode="edge")
        if self._ffmpeg is None:
            import imageio_ffmpeg

            self._ffmpeg = imageio_ffmpeg.write_frames(
                str(self.path),
                (width + pad_w, height + pad_h),
                fps=self.fps,
                codec="libx264",
                pix_fmt_in="rgb24",
                pix_fmt_out="yuv420p",
                macro_block_size=1,
                output_params=["-movflags", "+faststart", "-threads", "1", "-fflags", "+bitexact"],
                ffmpeg_log_level="error",
            )
            self._ffmpeg.send(None)
        self._ffmpeg.send(np.ascontiguousarray(frame))

    def close(self) -> Path:
        """Finish the file; returns its path."""
        if self.kind == "mp4" and self._ffmpeg is not None:
            self._ffmpeg.close()
            self._ffmpeg = None
        elif self.kind == "gif" and self._gif:
            import imageio.v3 as iio

            iio.imwrite(self.path, np.stack(self._gif), extension=".gif", duration=1000.0 / self.fps, loop=0)
            self._gif = []
        if self.count == 0:
            raise ValueError(f"no frames were written to {self.path}")
        return self.path

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(self, exc_type: type | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        if exc_type is None:
            self.close()
        elif self._ffmpeg is not None:
            self._ffmpeg.close()


def write_video(path: str | Path, frames: Iterable[np.ndarray], fps: float) -> Path:
    """Write ``frames`` (uint8 H×W×3 RGB) to ``path`` (``.mp4``, ``.gif`` or a folder of PNGs) at ``fps`` [Hz]."""
    with VideoWriter(path, fps) as out:
        for frame in frames:
            out.append(frame)
    return out.path
