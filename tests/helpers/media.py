"""Reading back what the renderers wrote."""

from __future__ import annotations

from pathlib import Path

import imageio_ffmpeg


def video_meta(path: str | Path) -> tuple[dict, int]:
    """(meta, frame count) of a video, read back through imageio-ffmpeg's own binary (no ffprobe):
    meta has `size` (width, height), `codec`, `pix_fmt` and `fps`."""
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    reader.close()
    return meta, imageio_ffmpeg.count_frames_and_secs(str(path))[0]
