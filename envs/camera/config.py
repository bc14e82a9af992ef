"""Camera settings of a scenario (its ``camera`` block), validated like the rest of the scenario file."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class CameraConfig(BaseModel):
    """Pinhole dashcam mounted on the ego.

    :param height_m: mounting height above the road [m]
    :param forward_m: mounting point ahead of the ego's centre [m]
    :param fov_deg: horizontal field of view [deg]
    :param pitch_deg: downward pitch [deg]
    :param width: image width [px] of frames given to the model
    :param height: image height [px] of frames given to the model
    :param far_m: nothing farther than this is drawn [m]
    :param noise_std: std of additive Gaussian sensor noise [0-255 levels]; 0 = off (seeded by the episode)
    :param motion_blur: blend this fraction of the previous frame into each frame; 0 = off
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    height_m: float = Field(1.3, gt=0.2, le=5.0)
    forward_m: float = Field(0.8, ge=-3.0, le=5.0)
    fov_deg: float = Field(90.0, gt=10.0, lt=170.0)
    pitch_deg: float = Field(2.0, ge=-30.0, le=30.0)
    width: int = Field(224, ge=16, le=4096)
    height: int = Field(224, ge=16, le=4096)
    far_m: float = Field(160.0, gt=10.0, le=1000.0)
    noise_std: float = Field(0.0, ge=0.0, le=64.0)
    motion_blur: float = Field(0.0, ge=0.0, lt=1.0)
