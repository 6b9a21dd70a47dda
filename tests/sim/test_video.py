"""Watching a run: ``scalf run --video`` writes a decodable MP4 and the snapshot strip, and the
rendering changes nothing in the simulation.

Rendering is offscreen (``MUJOCO_GL=egl``, set by the package; software EGL from Debian's Mesa,
part of this machine kind) and the MP4 is encoded by the ffmpeg binary of the ``imageio-ffmpeg``
wheel. Nothing here is skipped.
"""

from __future__ import annotations

import json
import subprocess
import sys

import imageio_ffmpeg
import numpy as np
import pytest
from PIL import Image

from scalf_casadi.sim.log import RunLog
from scalf_casadi.sim.video import SNAPSHOTS, VIDEO_FPS, VIDEO_SIZE

pytestmark = pytest.mark.slow

DURATION_S = 2.0


def _run(out, *extra):
    r = subprocess.run([sys.executable, "-m", "scalf_casadi.cli", "run", "trot-in-place",
                        "--set", f"duration={DURATION_S}", "--out", str(out), "--quiet", *extra],
                       capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr
    return r


@pytest.fixture(scope="module")
def video_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("video")
    return out, _run(out, "--video")


def test_video_decodes_with_one_frame_per_30th_of_a_second(video_run):
    out, r = video_run
    path = out / "video.mp4"
    assert path.stat().st_size > 10_000
    n_frames, secs = imageio_ffmpeg.count_frames_and_secs(str(path))
    assert n_frames == round(DURATION_S * VIDEO_FPS)
    assert secs == pytest.approx(DURATION_S, abs=0.1)
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    assert tuple(meta["size"]) == VIDEO_SIZE and meta["fps"] == pytest.approx(VIDEO_FPS)
    frames = [np.frombuffer(f, np.uint8).reshape(VIDEO_SIZE[1], VIDEO_SIZE[0], 3) for f in reader]
    assert len(frames) == n_frames
    assert all(f.std() > 10.0 for f in frames), "a blank frame"  # the scene, not a flat colour
    assert np.abs(frames[-1].astype(float) - frames[0]).mean() > 0.5, "the robot moves"
    assert f"{n_frames} frames at 30 fps" in r.stdout


def test_snapshot_strip(video_run):
    out, _ = video_run
    img = Image.open(out / "snapshots.png")
    w, h = img.size
    assert w > 3 * h and w >= SNAPSHOTS * 250, img.size  # a strip of six frames


def test_rendering_changes_nothing_in_the_run(video_run, tmp_path):
    out, _ = video_run
    _run(tmp_path)  # the same run without --video
    with_video, without = RunLog.load(out / "log.npz"), RunLog.load(tmp_path / "log.npz")
    for name in ("truth_p_W", "truth_rpy", "tau", "est_com", "stance"):
        np.testing.assert_array_equal(with_video[name], without[name], err_msg=name)
    a = json.loads((out / "metrics.json").read_text())
    b = json.loads((tmp_path / "metrics.json").read_text())
    assert a["roll_deg"] == b["roll_deg"] and a["estimation_error"] == b["estimation_error"]
