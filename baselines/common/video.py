"""Captions on video frames: what a viewer of a policy's video needs to read it (issue 35).

The envs colour the geoms of the parts a fault acts on in their ``rgb_array`` frames (a dead leg
red) and soccer names its players; this module writes the numbers on top: the step, the
return so far and the faults in force (the faulty ant), the score and the clock (soccer).
Pillow draws the text (it comes with matplotlib)."""

from __future__ import annotations

import numpy as np


def annotate(frame: np.ndarray, lines: list[str]) -> np.ndarray:
    """``frame`` with ``lines`` written top left, white on a dark band, in a font scaled to the
    frame's height."""
    from PIL import Image, ImageDraw, ImageFont

    image = Image.fromarray(np.ascontiguousarray(frame))
    draw = ImageDraw.Draw(image)
    size = max(10, frame.shape[0] // 24)
    try:
        font = ImageFont.load_default(size=size)
    except TypeError:  # Pillow before 10.1: one size
        font = ImageFont.load_default()
    y = 4
    for line in lines:
        box = draw.textbbox((6, y), line, font=font)
        draw.rectangle((box[0] - 3, box[1] - 2, box[2] + 3, box[3] + 2), fill=(0, 0, 0))
        draw.text((6, y), line, fill=(255, 255, 255), font=font)
        y = box[3] + 5
    return np.asarray(image)


def caption(env, episode_return: float) -> list[str]:
    """The caption lines of ``env``'s current frame: the faulty ant's step, return and active
    faults; soccer's score, clock and active faults."""
    active = ", ".join(str(f) for f in env.active_faults) or "none"
    if hasattr(env, "score"):
        seconds = env.step_count * env.dt
        return [f"blue {env.score['blue']} : {env.score['purple']} purple    {seconds:5.1f} s", f"faults: {active}"]
    return [f"step {env.step_count}    return {episode_return:.1f}", f"faults: {active}"]
