"""Side-by-side composites of views (dashcam, top-down) for videos, with a small caption on each panel."""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np


def caption(frame: np.ndarray, text: str) -> np.ndarray:
    """A copy of ``frame`` with ``text`` in the top-left corner on a dark band (legible on sky and road)."""
    out = frame.copy()
    scale = max(0.35, frame.shape[0] / 720.0)
    (w, h), base = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)
    cv2.rectangle(out, (0, 0), (w + 8, h + base + 6), (0, 0, 0), -1)
    cv2.putText(out, text, (4, h + 3), cv2.FONT_HERSHEY_SIMPLEX, scale, (255, 255, 255), 1, cv2.LINE_AA)
    return out


def side_by_side(frames: Sequence[np.ndarray], height: int | None = None, captions: Sequence[str] = ()) -> np.ndarray:
    """Panels scaled to one ``height`` [px] (default: the first panel's), keeping aspect ratios, left to right.

    ``captions`` (optional, one per panel) are drawn on the panels.
    """
    if not frames:
        raise ValueError("side_by_side needs at least one frame")
    height = int(height or frames[0].shape[0])
    panels = []
    for k, frame in enumerate(frames):
        h, w = frame.shape[:2]
        width = max(1, round(w * height / h))
        panel = frame if (h, w) == (height, width) else cv2.resize(frame, (width, height), interpolation=cv2.INTER_AREA)
        if k < len(captions) and captions[k]:
            panel = caption(panel, captions[k])
        panels.append(panel)
    return np.ascontiguousarray(np.hstack(panels))
