"""The view the service publishes: background choice (camera or plain) and the HUD line."""

from __future__ import annotations

import numpy as np

from schemas.foxglove import CompressedImage, RawImage
from services.ui.camera import CameraImageError, plain_background, rgb_from_image
from services.ui.compose import compose_view
from services.ui.config import UiConfig
from services.ui.flicker import FlickerMode
from services.ui.offer import StimulusOffer


def background_for(camera: CompressedImage | RawImage | None, now_ns: int, cfg: UiConfig) -> tuple[np.ndarray, str]:
    """The camera image if it is fresh (within ``camera_timeout_s`` of sim time), else a plain one.

    Returns ``(rgb, source)`` with ``source`` ``"camera"`` or ``"plain"``; an undrawable camera
    image raises :class:`CameraImageError`.
    """
    if camera is not None and abs(now_ns - camera.header.stamp_ns) <= cfg.camera_timeout_s * 1e9:
        return rgb_from_image(camera), "camera"
    return plain_background(cfg.width, cfg.height, cfg.background_grey), "plain"


def render(
    offer: StimulusOffer, camera: CompressedImage | RawImage | None, now_ns: int, cfg: UiConfig, note: str = ""
) -> np.ndarray:
    """The HMD view at sim time ``now_ns``: ``(H, W, 3)`` uint8 RGB."""
    try:
        background, source = background_for(camera, now_ns, cfg)
    except CameraImageError as exc:
        background, source = plain_background(cfg.width, cfg.height, cfg.background_grey), f"plain ({exc})"
    hud = (
        f"t {now_ns * 1e-9:8.2f} s  set {offer.set_id} {offer.set_name}  {offer.menu.refresh_hz:g} Hz display  {source}"
    )
    if note:
        hud += f"  {note}"
    mode: FlickerMode = cfg.flicker_mode  # type: ignore[assignment]
    return compose_view(background, offer.stimuli, now_ns * 1e-9, offer.menu.refresh_hz, mode, hud)
