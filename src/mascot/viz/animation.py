"""The whole run as an animation: the snapshot scene of Figure 3, frame by frame.

Frames are subsampled from the log (``speed`` simulated seconds per second of playback at
``fps`` frames per second, at most ``max_frames``). The static scene (workspace, regions,
axes, legend) is drawn once and only what moves is redrawn per frame (blitting on the Agg
canvas), and every frame is rendered once for both files: the GIF through Pillow (octree
palette), the MP4 (H.264) through the ffmpeg binary that the ``imageio-ffmpeg`` package
ships, so no system ffmpeg is needed. When no ffmpeg can be had the MP4 is skipped with a
warning that says why. Each file is written under a temporary name in the same directory
(``NAME.tmp.gif``) and renamed when complete.
"""

from __future__ import annotations

import logging
import math
import os
import time
from collections.abc import Generator
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from PIL import Image
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

from ..run.record import RunRecord
from .common import new_figure
from .snapshots import Scene, legend_handles

__all__ = ["animate", "frame_times", "ffmpeg_exe"]

log = logging.getLogger(__name__)

_BLOCK = 16  # frame sizes are multiples of this (H.264 macro blocks, no rescaling)


def frame_times(
    run: RunRecord, *, fps: float = 10.0, speed: float = 2.0, max_frames: int = 200
) -> np.ndarray:
    """Times (s) of the animation's frames: evenly spaced over the run, both ends included.

    Parameters
    ----------
    run
        The run.
    fps
        Playback frames per second.
    speed
        Simulated seconds per second of playback.
    max_frames
        Upper bound on the number of frames (at least 2).
    """
    if fps <= 0 or speed <= 0 or max_frames < 2:
        raise ValueError(
            f"animate: need `fps` > 0, `speed` > 0 and `max_frames` >= 2, got {fps}, {speed}, "
            f"{max_frames}"
        )
    span = run.t_end - run.t_start
    n = min(max_frames, max(2, math.ceil(span * fps / speed) + 1))
    return np.linspace(run.t_start, run.t_end, n)


def ffmpeg_exe() -> tuple[str | None, str]:
    """The ffmpeg binary for the MP4, and where it comes from (or why there is none).

    ``imageio_ffmpeg.get_ffmpeg_exe()`` honours ``IMAGEIO_FFMPEG_EXE``, then the binary in
    the wheel, then an ``ffmpeg`` on the PATH.

    Returns
    -------
    tuple
        ``(path, note)``: the executable (``None`` when there is none) and a short note for
        the log.
    """
    try:
        import imageio_ffmpeg
    except ImportError:
        return None, "the imageio-ffmpeg package is not installed (pip install imageio-ffmpeg)"
    try:
        exe = imageio_ffmpeg.get_ffmpeg_exe()
    except RuntimeError as err:
        return None, f"imageio-ffmpeg found no ffmpeg binary ({err})"
    return str(exe), f"ffmpeg {exe}"


class _Blitter:
    """Draws the static scene (workspace, regions, axes, legend) once, then only what moves."""

    def __init__(self, fig: Figure, scene: Scene, dpi: float) -> None:
        self.fig, self.scene = fig, scene
        fig.set_dpi(dpi)
        canvas = fig.canvas
        assert isinstance(canvas, FigureCanvasAgg)
        self.canvas = canvas
        self.moving = scene.moving_artists()
        for a in self.moving:
            a.set_animated(True)
        canvas.draw()
        self.background = canvas.copy_from_bbox(fig.bbox)

    @property
    def size(self) -> tuple[int, int]:
        """Frame width and height in pixels."""
        w, h = self.canvas.get_width_height()
        return int(w), int(h)

    def render(self, t: float) -> np.ndarray:
        """The frame at time ``t`` as an ``(h, w, 3)`` uint8 RGB array."""
        self.scene.update(t)
        self.canvas.restore_region(self.background)
        for a in self.moving:
            if a.get_visible():
                self.fig.draw_artist(a)
        rgba = np.asarray(self.canvas.buffer_rgba())
        return np.ascontiguousarray(rgba[:, :, :3])

    def close(self) -> None:
        for a in self.moving:
            a.set_animated(False)


_ROW_IN = 0.2  # height of one legend row (inches) at the animation's font size


def _frame_size(n_legend_rows: int, dpi: float) -> tuple[float, float]:
    """Figure size (inches) whose pixel size is a multiple of 16 in both directions."""
    w_px = _BLOCK * round(6.4 * dpi / _BLOCK)
    h_px = _BLOCK * math.ceil((6.6 + _ROW_IN * n_legend_rows) * dpi / _BLOCK)
    return w_px / dpi, h_px / dpi


def _figure(run: RunRecord, dpi: float, fontsize: float) -> tuple[Figure, Scene]:
    """The animation's figure: one scene with a legend of markers and agents below it."""
    n_agents = len(run.agents)
    agent_cols = 6
    agent_rows = math.ceil(n_agents / agent_cols)
    marker_rows = math.ceil(len(legend_handles(0.0)) / 3)
    fig = new_figure(_frame_size(agent_rows + marker_rows, dpi), dpi=dpi)
    height = fig.get_figheight()
    legend_h = (_ROW_IN * (agent_rows + marker_rows) + 0.1) / height
    # A fixed layout: a layout engine would re-measure every text on every frame.
    fig.subplots_adjust(left=0.11, right=0.97, bottom=legend_h + 0.5 / height, top=0.95)
    scene = Scene(fig.add_subplot(), run, fontsize=fontsize, time_format="{:.1f}")
    agents = fig.legend(
        handles=list(scene.trails.values()),
        loc="lower center",
        bbox_to_anchor=(0.5, 0.0),
        ncols=min(agent_cols, max(n_agents, 1)),
        fontsize=fontsize - 1,
        frameon=False,
        columnspacing=1.0,
        handlelength=1.5,
        borderaxespad=0.2,
    )
    markers = fig.legend(
        handles=legend_handles(scene.window),
        loc="lower center",
        bbox_to_anchor=(0.5, (_ROW_IN * agent_rows + 0.05) / height),
        ncols=3,
        fontsize=fontsize - 1,
        frameon=False,
        columnspacing=1.0,
        borderaxespad=0.2,
    )
    fig.add_artist(agents)
    fig.add_artist(markers)
    return fig, scene


def _mp4_writer(path: Path, size: tuple[int, int], fps: float) -> Generator[None, Any, None]:
    """An imageio-ffmpeg frame sink writing H.264 (yuv420p, playable everywhere)."""
    import imageio_ffmpeg

    gen: Generator[None, Any, None] = imageio_ffmpeg.write_frames(
        str(path),
        size,
        fps=fps,
        codec="libx264",
        pix_fmt_in="rgb24",
        pix_fmt_out="yuv420p",
        quality=7,
        macro_block_size=_BLOCK,
        ffmpeg_log_level="error",
        output_params=["-movflags", "+faststart"],
    )
    gen.send(None)
    return gen


def animate(
    run: RunRecord,
    path_gif: str | Path,
    path_mp4: str | Path | None = None,
    fps: float = 10.0,
    *,
    speed: float = 2.0,
    max_frames: int = 200,
    dpi: float = 100,
    fontsize: float = 10,
    progress: bool = True,
) -> list[Path]:
    """Write the run as an animated GIF and, when asked, an MP4.

    Parameters
    ----------
    run
        A run read by :func:`mascot.run.read.load_run`.
    path_gif
        The GIF to write.
    path_mp4
        The MP4 to write (``None``: no MP4). Skipped, with a warning saying why, when no
        ffmpeg can be had (:func:`ffmpeg_exe`).
    fps
        Playback frames per second.
    speed
        Simulated seconds per second of playback (2: a 20 s run plays in 10 s).
    max_frames
        Upper bound on the number of frames.
    dpi
        Resolution: the frame is 640 pixels wide at 100 dpi, its height grows with the
        legend (multiples of 16 pixels).
    fontsize
        Base font size (points).
    progress
        Show a rich progress bar on a terminal while rendering.

    Returns
    -------
    list of Path
        The files written (the GIF, then the MP4 when written).
    """
    times = frame_times(run, fps=fps, speed=speed, max_frames=max_frames)
    fig, scene = _figure(run, dpi, fontsize)
    gif = Path(path_gif)
    mp4 = Path(path_mp4) if path_mp4 is not None else None
    exe = None
    if mp4 is not None:
        exe, note = ffmpeg_exe()
        if exe is None:
            log.warning("%s not written: %s", mp4, note)
            mp4 = None
        else:
            log.debug("MP4 through %s", note)
    targets = [gif] + ([mp4] if mp4 is not None else [])
    tmps = {p: p.with_name(f"{p.stem}.tmp{p.suffix}") for p in targets}
    for p in targets:
        p.parent.mkdir(parents=True, exist_ok=True)
    console = Console(stderr=True)
    blit = _Blitter(fig, scene, dpi)
    frames: list[Image.Image] = []
    sink = None
    t0 = time.perf_counter()
    try:
        if mp4 is not None and exe is not None:
            sink = _mp4_writer(tmps[mp4], blit.size, fps)
        with Progress(
            TextColumn("{task.description}"),
            BarColumn(),
            TextColumn("{task.completed}/{task.total}"),
            TimeRemainingColumn(),
            console=console,
            transient=True,
            disable=not (progress and console.is_terminal),
        ) as bar:
            names = ", ".join(p.name for p in targets)
            task = bar.add_task(f"rendering {names}", total=len(times))
            for t in times:
                rgb = blit.render(float(t))
                im = Image.fromarray(rgb, "RGB")
                frames.append(
                    im.quantize(255, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE)
                )
                if sink is not None:
                    sink.send(rgb.tobytes())
                bar.advance(task)
        first, *rest = frames
        first.save(
            tmps[gif],
            format="GIF",
            save_all=True,
            append_images=rest,
            duration=int(round(1000 / fps)),
            loop=0,
        )
        if sink is not None:
            sink.close()
            sink = None
        for p in targets:
            os.replace(tmps[p], p)
            log.info("wrote %s", p)
    except BaseException:
        if sink is not None:
            sink.close()
        for tmp in tmps.values():
            tmp.unlink(missing_ok=True)
        raise
    finally:
        blit.close()
    log.debug("%d frames in %.2f s", len(times), time.perf_counter() - t0)
    return targets
