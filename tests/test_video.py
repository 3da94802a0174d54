"""Offscreen videos of a run (cpg_drake.viz.video): tiny renders only."""

import numpy as np
import pytest
from PIL import Image

from cpg_drake.simulation.run import RunScenario
from cpg_drake.simulation.scenarios import LoadScenario
from cpg_drake.viz.video import (CameraConfig, FrameTimes, LookAt, RenderVideo,
                             SaveFrame, _GifDelaysMs, _Smooth)

W, H, FPS = 160, 120, 10


@pytest.fixture(scope="module")
def run():
    scenario = LoadScenario(scenario_text="{duration_s: 0.3}")
    result = RunScenario(scenario)
    assert result.logs is not None and result.logs["t"].size > 10
    return scenario, result.logs


def _RobotPixels(frame):
    """Counts of orange (motors) and dark-blue (body) pixels in the middle
    half of the image."""
    h, w = frame.shape[:2]
    c = frame[h // 4:3 * h // 4, w // 4:3 * w // 4].astype(int)
    r, g, b = c[..., 0], c[..., 1], c[..., 2]
    orange = (r > 150) & (g > 60) & (g < 180) & (b < 100) & (r - b > 90)
    blue = (b - r > 25) & (r < 110) & (b < 190)
    return int(orange.sum()), int(blue.sum())


def _CheckFrame(frame):
    assert frame.shape == (H, W, 3)
    assert frame.std() > 20.0, "blank frame"
    orange, blue = _RobotPixels(frame)
    assert orange >= 5 and blue >= 50, (orange, blue)
    # Sky at the top right (no overlay there), ground at the bottom.
    assert np.all(np.abs(frame[1, -2].astype(int) - (204, 229, 255)) < 30)
    bottom = frame[-5:].reshape(-1, 3).astype(int)
    assert np.all(np.abs(bottom[:, 0] - bottom[:, 1]) < 20)  # grey
    assert 90 < bottom.mean() < 200


def _NoTempFiles(directory):
    assert not [p for p in directory.iterdir() if p.name.startswith(".")]


def test_gif(run, tmp_path):
    scenario, logs = run
    path = tmp_path / "run.gif"
    info = RenderVideo(scenario, logs, path, fps=FPS, width=W, height=H)
    expected = FrameTimes(logs["t"], FPS).size
    assert expected == 4  # 0, 0.1, 0.2, 0.3 s
    assert info["frames"] == expected and info["format"] == "gif"
    assert path.exists() and info["file_size_bytes"] == path.stat().st_size
    assert info["render_time_per_frame_s"] > 0
    with Image.open(path) as gif:
        assert gif.n_frames == expected
        assert gif.size == (W, H)
        assert gif.info["duration"] == 100
        frames = []
        for k in range(gif.n_frames):
            gif.seek(k)
            frames.append(np.asarray(gif.convert("RGB")))
    for frame in frames:
        _CheckFrame(frame)
    # The legs move (below the overlay's time stamp).
    moved = np.abs(frames[0][40:].astype(int) - frames[-1][40:]).max(axis=2)
    assert np.count_nonzero(moved > 40) > 10
    _NoTempFiles(tmp_path)


def test_mp4(run, tmp_path):
    imageio = pytest.importorskip("imageio.v2")
    pytest.importorskip("imageio_ffmpeg")
    scenario, logs = run
    path = tmp_path / "run.MP4"
    info = RenderVideo(scenario, logs, path, fps=FPS, width=W, height=H,
                       title="test run")
    assert info["frames"] == 4 and info["format"] == "mp4"
    assert info["duration_s"] == pytest.approx(0.4)
    reader = imageio.get_reader(str(path), format="FFMPEG")
    try:
        meta = reader.get_meta_data()
        assert meta["codec"] == "h264"
        assert meta["pix_fmt"].startswith("yuv420p")
        assert meta["fps"] == pytest.approx(FPS)
        frames = [np.asarray(f) for f in reader]
    finally:
        reader.close()
    assert len(frames) == 4
    for frame in frames:
        _CheckFrame(frame)
    _NoTempFiles(tmp_path)


def test_save_frame(run, tmp_path):
    scenario, logs = run
    path = tmp_path / "frame.png"
    info = SaveFrame(scenario, logs, 99.0, path, width=W, height=H,
                     overlay=False)
    assert info["time_s"] == pytest.approx(logs["t"][-1])  # clamped
    with Image.open(path) as image:
        frame = np.asarray(image.convert("RGB"))
    _CheckFrame(frame)
    # Without the overlay the top-left corner is sky too.
    assert np.all(np.abs(frame[1, 1].astype(int) - (204, 229, 255)) < 30)
    _NoTempFiles(tmp_path)


def test_bad_arguments(run, tmp_path):
    scenario, logs = run
    for name in ("run.avi", "run", "run.gif.txt"):
        with pytest.raises(ValueError, match="must end in one of"):
            RenderVideo(scenario, logs, tmp_path / name, width=W, height=H)
    with pytest.raises(ValueError, match="even width and height"):
        RenderVideo(scenario, logs, tmp_path / "a.mp4", width=161, height=H)
    with pytest.raises(ValueError, match="width"):
        RenderVideo(scenario, logs, tmp_path / "a.gif", width=0, height=H)
    with pytest.raises(ValueError, match="fps"):
        RenderVideo(scenario, logs, tmp_path / "a.gif", fps=0, width=W,
                    height=H)
    with pytest.raises(ValueError, match="50 fps"):
        RenderVideo(scenario, logs, tmp_path / "a.gif", fps=60, width=W,
                    height=H)
    with pytest.raises(ValueError, match="PNG"):
        SaveFrame(scenario, logs, 0.0, tmp_path / "a.jpg", width=W,
                  height=H)
    with pytest.raises(ValueError, match="fov_y_deg"):
        RenderVideo(scenario, logs, tmp_path / "a.gif", width=W, height=H,
                    camera=CameraConfig(fov_y_deg=0.0))
    bad = dict(logs, plant_state=logs["plant_state"][:10])
    with pytest.raises(ValueError, match="rows"):
        RenderVideo(scenario, bad, tmp_path / "a.gif", width=W, height=H)
    with pytest.raises(ValueError, match="no frames"):
        RenderVideo(scenario, logs, tmp_path / "a.gif", width=W, height=H,
                    start_s=5.0)
    assert list(tmp_path.iterdir()) == []


def test_camera_math():
    X = LookAt([-2.0, 2.0, 1.0], [0.0, 0.0, 0.0])
    R = X.rotation().matrix()
    forward = np.array([2.0, -2.0, -1.0]) / 3.0
    np.testing.assert_allclose(R[:, 2], forward, atol=1e-12)  # +z looks
    assert R[2, 1] < 0  # image +y (down) points down in the world
    assert abs(R[2, 0]) < 1e-12  # no roll: image x is horizontal
    np.testing.assert_allclose(X.translation(), [-2.0, 2.0, 1.0])

    t = np.arange(0.0, 2.0, 0.01)
    line = np.stack([3.0 * t + 1.0, -t])
    np.testing.assert_allclose(_Smooth(line, t, 0.5), line, atol=1e-12)
    bob = np.sin(2 * np.pi * 5.0 * t)  # a 5 Hz bob averages out
    assert np.abs(_Smooth(bob, t, 0.6)[30:-30]).max() < 0.1

    assert FrameTimes([0.0, 0.3], 10).size == 4
    assert FrameTimes([1.0, 1.05], 10).tolist() == [1.0]
    assert sum(_GifDelaysMs(30, 30)) == 1000
