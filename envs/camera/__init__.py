"""Dashcam camera: first-person frames drawn with OpenCV from the ground truth, plus top-down views, composites and
a video writer.

>>> cam = Dashcam(env.unwrapped.road, info["testbed_episode"], width=224, height=224)   # doctest: +SKIP
>>> frame = cam.render(info["truth"])                                            # uint8 H×W×3 RGB
"""

from envs.camera.compose import caption, side_by_side
from envs.camera.config import CameraConfig
from envs.camera.dashcam import BLINK_HZ, Dashcam, blink_on
from envs.camera.topdown import TopDown
from envs.camera.video import VideoWriter, write_video

__all__ = [
    "BLINK_HZ",
    "CameraConfig",
    "Dashcam",
    "TopDown",
    "VideoWriter",
    "blink_on",
    "caption",
    "side_by_side",
    "write_video",
]
