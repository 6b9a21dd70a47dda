"""Watching a run: an MP4 rendered offscreen by MuJoCo and a snapshot strip (the paper's Fig. 13).

Rendering never touches the simulation. During the run a :class:`FrameRecorder` (the loop's
``observer``) only copies the plant's ``qpos``, ``mocap_pos`` and ``mocap_quat`` at
:data:`VIDEO_FPS`; after the run, :func:`write_video` and :func:`write_snapshots` put each copy
into a separate ``MjData`` of the same model, run ``mj_forward`` there and render it. With
``--video`` off nothing is recorded and nothing here is imported.

Offscreen rendering needs an OpenGL platform chosen before ``mujoco`` is first imported: the
package sets ``MUJOCO_GL=egl`` unless the variable is set already (``scalf_casadi/__init__.py``;
EGL renders in software without a GPU, about 0.1-0.2 s per 640 x 480 frame on 2 cores);
``MUJOCO_GL=osmesa`` works as well where Debian's ``libosmesa6`` is installed. The video is drawn
without shadows and floor reflection (about 40 ms a frame instead of 120 ms); the snapshots with
them. The MP4 is H.264
(yuv420p) written through the ffmpeg binary that the ``imageio-ffmpeg`` wheel ships, so nothing is
downloaded at run time.

Camera: a free camera whose look-at point follows the trunk centre (x, y in W, z fixed at
:data:`LOOKAT_HEIGHT_M`) from a fixed direction in W (:data:`CAMERA_AZIMUTH_DEG`,
:data:`CAMERA_ELEVATION_DEG`) and distance :data:`CAMERA_DISTANCE_M`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from scalf_casadi.conventions import LEGS

VIDEO_FPS = 30.0
"""Frames per second of the MP4 (and the recorder's sampling rate), 1/s."""
VIDEO_SIZE = (640, 480)
"""Width and height of a frame, pixels (multiples of 16 for H.264)."""
SNAPSHOTS = 6
"""Frames in the snapshot strip."""
CAMERA_DISTANCE_M = 3.0
CAMERA_AZIMUTH_DEG = 120.0
CAMERA_ELEVATION_DEG = -18.0
LOOKAT_HEIGHT_M = 0.45
VIDEO_FILE = "video.mp4"
SNAPSHOT_FILE = "snapshots.png"

_STANCE_COLOUR = "#2e8b57"
_SWING_COLOUR = "#e07b00"


class RenderError(RuntimeError):
    """Offscreen rendering or encoding is not available (the message says what to install/set)."""


@dataclass
class FrameRecorder:
    """The loop's ``observer`` for a video: copies the pose of the scene at ``fps``.

    Attributes:
        fps: recording rate, frames per simulated second.
        t: (F,) simulated time of each frame, s.
        qpos, mocap_pos, mocap_quat: per frame, copies of the plant's ``MjData`` fields.
        model: the plant's model (read only, set at the first call).
    """

    fps: float = VIDEO_FPS
    t: list[float] = field(default_factory=list)
    qpos: list[np.ndarray] = field(default_factory=list)
    mocap_pos: list[np.ndarray] = field(default_factory=list)
    mocap_quat: list[np.ndarray] = field(default_factory=list)
    model: Any = None

    def __call__(self, plant: Any) -> None:
        d = plant.data
        if d.time < (len(self.t) + 1) / self.fps - 1e-9:  # frame k shows t = k / fps, k >= 1
            return
        if self.model is None:
            self.model = plant.model
        self.t.append(float(d.time))
        self.qpos.append(d.qpos.copy())
        self.mocap_pos.append(d.mocap_pos.copy())
        self.mocap_quat.append(d.mocap_quat.copy())

    def __len__(self) -> int:
        return len(self.t)


def check_video() -> None:
    """Check, in well under a second, that frames can be rendered offscreen and encoded.

    Raises:
        RenderError: saying what to install or set.
    """
    try:
        import imageio_ffmpeg

        imageio_ffmpeg.get_ffmpeg_exe()
    except (ImportError, RuntimeError) as e:
        raise RenderError(f"needs imageio-ffmpeg and its ffmpeg binary (pip install "
                          f"imageio-ffmpeg): {e}") from None
    model = mujoco.MjModel.from_xml_string('<mujoco><worldbody><geom size="1 1 .1" '
                                           'type="plane"/></worldbody></mujoco>')
    try:
        renderer = mujoco.Renderer(model, height=16, width=16)
    except Exception as e:  # noqa: BLE001 - no GL platform: say what to set
        raise RenderError(_gl_hint(e)) from None
    renderer.close()


def _gl_hint(e: BaseException) -> str:
    import os

    return (f"offscreen rendering failed with MUJOCO_GL={os.environ.get('MUJOCO_GL', '')!r} "
            f"({type(e).__name__}: {' '.join(str(e).split())}); set MUJOCO_GL=egl (or osmesa "
            "with Debian's libosmesa6) before mujoco is first imported")


class _FrameRenderer:
    """Renders recorded poses into RGB arrays from a private ``MjData``."""

    def __init__(self, rec: FrameRecorder, size: tuple[int, int] = VIDEO_SIZE,
                 fast: bool = False) -> None:
        if rec.model is None or not len(rec):
            raise RenderError("no frame was recorded (the run ended before its first tick)")
        self.rec, self.model = rec, rec.model
        self.data = mujoco.MjData(self.model)
        w, h = size
        vis = self.model.vis.global_
        if vis.offwidth < w or vis.offheight < h:
            raise RenderError(f"the model's offscreen buffer {vis.offwidth}x{vis.offheight} is "
                              f"smaller than {w}x{h}")
        try:
            self.renderer = mujoco.Renderer(self.model, height=h, width=w)
        except Exception as e:  # noqa: BLE001 - no GL platform: say what to set
            raise RenderError(_gl_hint(e)) from None
        if fast:  # software GL: shadows and the floor's reflection triple the time of a frame
            self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
            self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.camera.distance = CAMERA_DISTANCE_M
        self.camera.azimuth = CAMERA_AZIMUTH_DEG
        self.camera.elevation = CAMERA_ELEVATION_DEG
        self.trunk = self.model.body("trunk").id

    def render(self, i: int) -> np.ndarray:
        """Frame ``i`` of the recording as an (H, W, 3) uint8 array."""
        d, rec = self.data, self.rec
        d.qpos[:] = rec.qpos[i]
        d.qvel[:] = 0.0
        if self.model.nmocap:
            d.mocap_pos[:] = rec.mocap_pos[i]
            d.mocap_quat[:] = rec.mocap_quat[i]
        d.time = rec.t[i]
        mujoco.mj_forward(self.model, d)
        x, y, _ = d.xpos[self.trunk]
        self.camera.lookat[:] = (x, y, LOOKAT_HEIGHT_M)
        self.renderer.update_scene(d, self.camera)
        return self.renderer.render()

    def close(self) -> None:
        self.renderer.close()


def write_video(rec: FrameRecorder, path: Path, progress: bool = False) -> int:
    """Encode every recorded frame into an H.264 MP4 at ``rec.fps``; returns the frame count.

    Raises:
        RenderError: no GL platform, no frames, or ffmpeg failed.
    """
    try:
        import imageio_ffmpeg
    except ImportError as e:
        raise RenderError(f"--video needs imageio-ffmpeg (pip install imageio-ffmpeg): {e}") \
            from None
    frames = _FrameRenderer(rec, fast=True)
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(rec), unit="frame", desc="video", mininterval=0.5)
    done = False
    try:
        writer = imageio_ffmpeg.write_frames(str(tmp), VIDEO_SIZE, fps=rec.fps, codec="libx264",
                                             quality=7, macro_block_size=16,
                                             ffmpeg_log_level="error")
        writer.send(None)  # start ffmpeg
        try:
            for i in range(len(rec)):
                writer.send(np.ascontiguousarray(frames.render(i)))
                if bar is not None:
                    bar.update(1)
        finally:
            writer.close()
        tmp.replace(path)
        done = True
    except (OSError, RuntimeError) as e:
        raise RenderError(f"encoding {path.name} failed: {' '.join(str(e).split())}") from None
    finally:
        if not done:  # also on Ctrl-C: no half-written video is left behind
            tmp.unlink(missing_ok=True)
        frames.close()
        if bar is not None:
            bar.close()
    return len(rec)


def snapshot_indices(rec: FrameRecorder, n: int = SNAPSHOTS, start_s: float = 0.0) -> list[int]:
    """Indices of ``n`` recorded frames spread evenly over ``[start_s, end]`` (fewer if short)."""
    t = np.asarray(rec.t)
    if t.size == 0:
        return []
    t0 = min(max(start_s, t[0]), t[-1])
    targets = np.linspace(t0, t[-1], n)
    return sorted({int(np.argmin(np.abs(t - x))) for x in targets})


def write_snapshots(rec: FrameRecorder, log: Any, path: Path, n: int = SNAPSHOTS,
                    start_s: float = 0.0, title: str | None = None) -> list[float]:
    """A strip of ``n`` frames, each titled with its time and marked with every leg's phase.

    Under each frame, the four legs in their places (front FL FR, rear RL RR) read S (stance)
    or W (swing), from the log's ``stance`` channel at the nearest tick; a leg whose phase is
    not logged reads ``?``.

    Returns:
        The times of the frames shown, s.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    idx = snapshot_indices(rec, n, start_s)
    frames = _FrameRenderer(rec)
    try:
        images = [frames.render(i) for i in idx]
    finally:
        frames.close()
    t_log = log["t"]
    stance = log["stance"]
    fig = Figure(figsize=(2.6 * len(idx), 2.9), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, len(idx), squeeze=False, height_ratios=[4.0, 1.0])
    times = []
    for col, (i, img) in enumerate(zip(idx, images)):
        t = rec.t[i]
        times.append(t)
        ax = axes[0, col]
        ax.imshow(img)
        ax.set_axis_off()
        ax.set_title(f"t = {t:.2f} s", fontsize="medium")
        phase = None
        if t_log.size:
            phase = stance[int(np.argmin(np.abs(t_log - t)))]
        _leg_phases(axes[1, col], phase)
    if title:
        fig.suptitle(title)
    fig.savefig(path)
    return times


def _leg_phases(ax: Any, phase: np.ndarray | None) -> None:
    """The four legs as a 2 x 2 grid of labelled boxes: S (stance, green) or W (swing, orange)."""
    ax.set_xlim(0, 2)
    ax.set_ylim(0, 2)
    ax.set_axis_off()
    places = {"FL": (0, 1), "FR": (1, 1), "RL": (0, 0), "RR": (1, 0)}
    for leg_i, leg in enumerate(LEGS):
        x, y = places[leg]
        v = None if phase is None else phase[leg_i]
        if v is None or not np.isfinite(v):
            label, colour = "?", "lightgrey"
        else:
            label, colour = ("S", _STANCE_COLOUR) if v > 0.5 else ("W", _SWING_COLOUR)
        ax.add_patch(_box(x + 0.05, y + 0.08, 0.9, 0.84, colour))
        ax.text(x + 0.5, y + 0.5, f"{leg} {label}", ha="center", va="center", color="white",
                fontsize="small", fontweight="bold")


def _box(x: float, y: float, w: float, h: float, colour: str) -> Any:
    from matplotlib.patches import Rectangle

    return Rectangle((x, y), w, h, facecolor=colour, edgecolor="none")
