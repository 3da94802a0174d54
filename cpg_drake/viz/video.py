"""Offscreen videos of a run: a camera follows the robot, VTK renders.

``RenderVideo`` replays the logged plant state (``logs["plant_state"]``,
the full [q; v] of the MultibodyPlant) in a render-only diagram -- a plant
with the scenario's robot and terrain and a SceneGraph with a
RenderEngineVtk, never simulated -- and writes an MP4 (imageio's ffmpeg,
libx264, yuv420p) or a GIF (Pillow), chosen by the file extension::

    result = RunScenario(LoadScenario(scenario_text="{duration_s: 2}"))
    info = RenderVideo(scenario, result.logs, "trot.mp4")
    SaveFrame(scenario, result.logs, 1.0, "trot.png")

Each frame sets the plant positions (interpolated between log samples),
then asks SceneGraph's QueryObject for a colour image from a camera posed
in the world frame, so the camera moves freely without a sensor system.
The camera sits at a fixed world offset (behind-left, above) from the
body's smoothed position and looks at it: it follows x, y and z but not
the body's roll and pitch (and, optionally, a smoothed yaw). In the video
the plain ground box gets a 1 m checkerboard texture, so that the motion
shows against it.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
import tempfile
import time
from pathlib import Path

import numpy as np
from pydrake.geometry import (Box, ClippingRange, ColorRenderCamera,
                              GeometryInstance, LightParameter,
                              MakeRenderEngineVtk, PerceptionProperties,
                              RenderCameraCore, RenderEngineVtkParams,
                              RenderLabel, Rgba, Role)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlant
from pydrake.multibody.tree import QuaternionFloatingJoint
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.sensors import CameraInfo

from cpg_drake.config_fields import IsNumber, Join, Require, RequireNumber

__all__ = ["VIDEO_FORMATS", "CameraConfig", "VideoRenderer", "FrameTimes",
           "CameraPoses", "LookAt", "RenderVideo", "SaveFrame"]

# Extension -> format.
VIDEO_FORMATS = {".mp4": "mp4", ".gif": "gif"}
_RENDERER = "cpg_drake_video"
_SKY = (0.80, 0.88, 0.97)
# Ground checkerboard (the terrain's ground is 0.55, 0.57, 0.55).
_TILE_LIGHT = (150, 155, 150)
_TILE_DARK = (124, 128, 124)


@dataclasses.dataclass
class CameraConfig:
    """Where the following camera is and how it sees.

    Attributes:
        offset_m: Camera position relative to the (smoothed) body position,
            in the world frame (or in the smoothed-yaw frame with
            follow_yaw): behind (-x), left (+y) and above the robot, which
            walks along +x.
        target_offset_m: The point looked at, relative to the (smoothed)
            body position.
        fov_y_deg: Vertical field of view.
        smoothing_s: Width of the centered moving average applied to the
            body position (and yaw) the camera follows, so that it does not
            bob with each step; 0 follows exactly.
        follow_yaw: Rotate the offset with the body's smoothed yaw (a
            chase camera) instead of keeping it fixed in the world.
        near_m, far_m: Clipping range; far must cover the ground box.
        tile_m: Side of the checkerboard tiles drawn on the ground (in
            the video only); 0 for the plain ground.
        sun_direction: Direction (world frame) the sun light points.
        sun_intensity, headlight_intensity: Of the sun and of a light
            fixed to the camera; 0 for none (both 0: VTK's default
            headlight). (No shadows: with
            cast_shadows, VTK darkens the whole scene about 40%, the shadow
            of the robot is faint, and a frame takes 3x longer.)
    """

    offset_m: tuple = (-1.9, 2.4, 1.05)
    target_offset_m: tuple = (0.0, 0.0, -0.15)
    fov_y_deg: float = 45.0
    smoothing_s: float = 0.6
    follow_yaw: bool = False
    near_m: float = 0.05
    far_m: float = 150.0
    tile_m: float = 1.0
    sun_direction: tuple = (0.35, -0.45, -1.0)
    sun_intensity: float = 0.85
    headlight_intensity: float = 0.45

    def Validate(self, prefix: str = "camera") -> None:
        """Raises ValueError naming the first bad field (under ``prefix``)."""
        for name in ("offset_m", "target_offset_m", "sun_direction"):
            value = getattr(self, name)
            Require(np.shape(value) == (3,) and
                    all(IsNumber(float(v)) for v in value),
                    Join(prefix, name), "3 finite numbers", value)
        Require(not np.allclose(self.offset_m, self.target_offset_m),
                Join(prefix, "offset_m"), "different from target_offset_m "
                "(the camera needs a direction)", self.offset_m)
        RequireNumber(self.fov_y_deg, Join(prefix, "fov_y_deg"), ge=1,
                      le=170)
        RequireNumber(self.smoothing_s, Join(prefix, "smoothing_s"), ge=0)
        RequireNumber(self.near_m, Join(prefix, "near_m"), gt=0)
        RequireNumber(self.far_m, Join(prefix, "far_m"), gt=self.near_m)
        Require(np.linalg.norm(np.asarray(self.sun_direction, float)) > 1e-9,
                Join(prefix, "sun_direction"), "nonzero", self.sun_direction)
        for name in ("sun_intensity", "headlight_intensity", "tile_m"):
            RequireNumber(getattr(self, name), Join(prefix, name), ge=0)


def _CheckSize(width, height, fps=None):
    for name, value in (("width", width), ("height", height)):
        RequireNumber(int(value) if isinstance(value, np.integer) else value,
                      f"video {name} (pixels)", ge=16, le=4096, integer=True)
    if fps is not None:
        RequireNumber(fps, "video fps", gt=0, le=120)


def VideoFormat(path) -> str:
    """"mp4" or "gif" from the extension of ``path``; ValueError
    otherwise."""
    suffix = Path(path).suffix.lower()
    if suffix not in VIDEO_FORMATS:
        raise ValueError(f"video file {str(path)!r} must end in one of "
                         f"{sorted(VIDEO_FORMATS)} (the extension chooses "
                         f"the format), got {suffix or 'no extension'!r}")
    return VIDEO_FORMATS[suffix]


def LookAt(eye, target) -> RigidTransform:
    """X_WC of a Drake camera at ``eye`` looking at ``target`` with the
    world +z up in the image (camera frame: +x right, +y down, +z
    forward)."""
    eye, target = np.asarray(eye, float), np.asarray(target, float)
    forward = target - eye
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    if np.linalg.norm(right) < 1e-6:  # looking straight down or up
        right = np.array([0.0, -1.0, 0.0])
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    R = np.column_stack([right, down, forward])
    return RigidTransform(RotationMatrix(R), eye)


def FrameTimes(t, fps: float) -> np.ndarray:
    """Frame times from the first to the last log time at ``fps``."""
    t = np.asarray(t, dtype=float)
    if t.size == 0:
        raise ValueError("the logs have no samples (logs['t'] is empty)")
    span = float(t[-1] - t[0])
    n = int(math.floor(span * fps + 1e-6)) + 1
    return t[0] + np.arange(n) / float(fps)


def _Smooth(values, t, width_s):
    """Centered moving average over ``width_s`` (shrinking symmetrically at
    the ends, so constant-velocity motion is followed without lag)."""
    values = np.asarray(values, dtype=float)
    if width_s <= 0 or values.shape[-1] < 3:
        return values.copy()
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    half = max(int(round(0.5 * width_s / max(dt, 1e-9))), 0)
    if half == 0:
        return values.copy()
    n = values.shape[-1]
    csum = np.concatenate([np.zeros(values.shape[:-1] + (1,)),
                           np.cumsum(values, axis=-1)], axis=-1)
    idx = np.arange(n)
    k = np.minimum(np.minimum(idx, n - 1 - idx), half)
    return (csum[..., idx + k + 1] - csum[..., idx - k]) / (2 * k + 1)


def _Yaw(quat_wxyz):
    w, x, y, z = quat_wxyz
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


class VideoRenderer:
    """A render-only diagram of a scenario: the plant (same time step,
    robot and terrain; never simulated), a SceneGraph with a VTK renderer,
    and a world-posed colour camera.

    Use ``SetPositions(q)`` then ``Render(X_WC)``.
    """

    def __init__(self, scenario, width: int = 640, height: int = 480,
                 camera: CameraConfig | None = None):
        from cpg_drake.robot.model import BODY_NAME, AddQuadruped
        from cpg_drake.robot.terrain import AddTerrain

        _CheckSize(width, height)
        self.camera = CameraConfig() if camera is None else camera
        self.camera.Validate()
        self.width, self.height = int(width), int(height)
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlant(scenario.plant_config,
                                               builder)
        # PD gains need a SAP plant and change nothing in a replay.
        robot = dataclasses.replace(scenario.robot, pd_controlled=False)
        model = AddQuadruped(plant, robot)
        self.terrain = AddTerrain(plant, scenario.terrain)
        plant.Finalize()
        scene_graph.AddRenderer(_RENDERER, MakeRenderEngineVtk(
            RenderEngineVtkParams(
                default_clear_color=list(_SKY),
                lights=self._Lights())))
        self._TileGround(plant, scene_graph, scenario.terrain)
        self.diagram = builder.Build()
        self.plant, self.scene_graph = plant, scene_graph
        self.body = plant.GetBodyByName(BODY_NAME, model)
        self.context = self.diagram.CreateDefaultContext()
        self.plant_context = plant.GetMyMutableContextFromRoot(self.context)
        self.sg_context = scene_graph.GetMyContextFromRoot(self.context)
        self.nq, self.nv = plant.num_positions(), plant.num_velocities()
        # Quaternion slices of the floating joints (re-normalised after
        # interpolation).
        self.quaternion_starts = [
            plant.get_joint(j).position_start()
            for j in plant.GetJointIndices()
            if isinstance(plant.get_joint(j), QuaternionFloatingJoint)]
        if not (self.body.is_floating_base_body()
                and self.body.has_quaternion_dofs()):
            raise ValueError(f"the robot's {BODY_NAME!r} must be a floating "
                             f"base body with a quaternion")
        self.body_q_start = self.body.floating_positions_start()
        fov = math.radians(self.camera.fov_y_deg)
        self._camera = ColorRenderCamera(RenderCameraCore(
            _RENDERER, CameraInfo(self.width, self.height, fov),
            ClippingRange(self.camera.near_m, self.camera.far_m),
            RigidTransform()), False)

    def _Lights(self):
        cam = self.camera
        lights = []
        if cam.sun_intensity > 0:  # fixed in the world
            lights.append(LightParameter(
                type="directional", frame="world",
                direction=list(map(float, cam.sun_direction)),
                intensity=float(cam.sun_intensity)))
        if cam.headlight_intensity > 0:  # so that nothing is black
            lights.append(LightParameter(
                type="directional", frame="camera", direction=[0.0, 0.0, 1.0],
                intensity=float(cam.headlight_intensity)))
        return lights

    def _TileGround(self, plant, scene_graph, config):
        """Swaps the plain ground box for a checkerboard-textured one of the
        same size and pose (perception role only), so that the motion shows.
        (A texture aliases far less in the distance than thin grid-line
        boxes, and one box is one VTK actor.)"""
        from PIL import Image
        spacing = self.camera.tile_m
        if spacing <= 0:
            return
        inspector = scene_graph.model_inspector()
        ground = None
        for gid in plant.GetVisualGeometriesForBody(plant.world_body()):
            shape = inspector.GetShape(gid)
            if inspector.GetName(gid).endswith("ground_visual") and \
                    isinstance(shape, Box) and \
                    inspector.GetPerceptionProperties(gid) is not None:
                ground = gid
                break
        if ground is not None:
            size = (shape.width(), shape.depth())
            thickness = shape.height()
            X_WG = inspector.GetPoseInFrame(ground)
            scene_graph.RemoveRole(plant.get_source_id(), ground,
                                   Role.kPerception)
        else:  # a thin overlay just above z = 0
            size = (config.ground_visual_size_m,) * 2
            thickness = 0.004
            X_WG = RigidTransform([0.0, 0.0, 0.5 * thickness])
        tiles = [max(int(round(s / spacing)), 1) for s in size]
        px = int(np.clip(4096 // max(tiles), 4, 32))
        yy, xx = np.mgrid[0:tiles[1] * px, 0:tiles[0] * px]
        odd = ((xx // px) + (yy // px)) % 2 == 1
        texture = np.empty(odd.shape + (3,), np.uint8)
        texture[:] = _TILE_LIGHT
        texture[odd] = _TILE_DARK
        self._texture_dir = tempfile.TemporaryDirectory(
            prefix="cpg_drake_video_")
        png = os.path.join(self._texture_dir.name, "ground.png")
        Image.fromarray(texture).save(png)
        source = scene_graph.RegisterSource("video_ground")
        instance = GeometryInstance(X_WG, Box(size[0], size[1], thickness),
                                    "video_ground")
        props = PerceptionProperties()
        props.AddProperty("phong", "diffuse", Rgba(1.0, 1.0, 1.0, 1.0))
        props.AddProperty("phong", "diffuse_map", png)
        props.AddProperty("label", "id", RenderLabel.kDontCare)
        instance.set_perception_properties(props)
        scene_graph.RegisterAnchoredGeometry(source, instance)

    def CheckState(self, plant_state) -> None:
        """Raises ValueError if ``plant_state`` does not fit this plant."""
        rows = np.shape(plant_state)[0]
        if rows != self.nq + self.nv and rows != self.nq:
            raise ValueError(
                f"logs['plant_state'] has {rows} rows; the scenario's plant "
                f"has nq + nv = {self.nq} + {self.nv} = "
                f"{self.nq + self.nv} (logs from another robot?)")

    def Positions(self, t_log, plant_state, times) -> np.ndarray:
        """Plant positions (nq, len(times)) linearly interpolated from the
        log, quaternions sign-aligned and re-normalised."""
        self.CheckState(plant_state)
        q = np.asarray(plant_state, dtype=float)[:self.nq]
        t_log = np.asarray(t_log, dtype=float)
        if q.shape[1] != t_log.size:
            raise ValueError(f"logs['plant_state'] has {q.shape[1]} samples "
                             f"but logs['t'] has {t_log.size}")
        q = q.copy()
        for s in self.quaternion_starts:  # q and -q: keep neighbours close
            quat = q[s:s + 4]
            flip = np.cumprod(np.where(
                np.sum(quat[:, 1:] * quat[:, :-1], axis=0) < 0, -1.0, 1.0))
            quat[:, 1:] *= flip
        times = np.atleast_1d(np.asarray(times, dtype=float))
        out = np.empty((self.nq, times.size))
        if t_log.size == 1:
            out[:] = q[:, :1]
        else:
            for i in range(self.nq):
                out[i] = np.interp(times, t_log, q[i])
        for s in self.quaternion_starts:
            norm = np.linalg.norm(out[s:s + 4], axis=0)
            out[s:s + 4] /= np.where(norm > 0, norm, 1.0)
        return out

    def SetPositions(self, q) -> None:
        """Poses the render-only plant at the positions q."""
        self.plant.SetPositions(self.plant_context, np.asarray(q, float))

    def Render(self, X_WC: RigidTransform) -> np.ndarray:
        """An RGB image (height, width, 3) uint8 from a camera at X_WC."""
        query = self.scene_graph.get_query_output_port().Eval(
            self.sg_context)
        image = query.RenderColorImage(
            self._camera, self.scene_graph.world_frame_id(), X_WC)
        return np.array(image.data[:, :, :3], dtype=np.uint8, copy=True)


def CameraPoses(renderer: VideoRenderer, t_log, plant_state,
                times) -> list:
    """World poses X_WC of the following camera at ``times``."""
    cam = renderer.camera
    q = np.asarray(plant_state, dtype=float)
    s = renderer.body_q_start
    t_log = np.asarray(t_log, dtype=float)
    p = _Smooth(q[s + 4:s + 7], t_log, cam.smoothing_s)
    yaw = _Smooth(np.unwrap(_Yaw(q[s:s + 4])), t_log, cam.smoothing_s)
    times = np.atleast_1d(np.asarray(times, dtype=float))
    if t_log.size == 1:
        p_t = np.repeat(p[:, :1], times.size, axis=1)
        yaw_t = np.repeat(yaw[:1], times.size)
    else:
        p_t = np.stack([np.interp(times, t_log, p[i]) for i in range(3)])
        yaw_t = np.interp(times, t_log, yaw)
    offset = np.asarray(cam.offset_m, float)
    target = np.asarray(cam.target_offset_m, float)
    poses = []
    for k in range(times.size):
        R = RotationMatrix.MakeZRotation(yaw_t[k] if cam.follow_yaw else
                                         0.0).matrix()
        body = p_t[:, k]
        poses.append(LookAt(body + R @ offset, body + R @ target))
    return poses


@functools.lru_cache(maxsize=8)
def _Font(font_px):
    from PIL import ImageFont
    try:
        return ImageFont.load_default(size=font_px)
    except TypeError:  # Pillow < 10.1: a small bitmap font
        return ImageFont.load_default()


def _Overlay(frame, text_lines, font_px):
    from PIL import Image, ImageDraw
    image = Image.fromarray(frame)
    draw = ImageDraw.Draw(image)
    font = _Font(font_px)
    pad = max(font_px // 3, 2)
    y = pad
    for line in text_lines:
        if not line:
            continue
        box = draw.textbbox((pad, y), line, font=font)
        draw.rectangle((box[0] - pad // 2, box[1] - pad // 2,
                        box[2] + pad // 2, box[3] + pad // 2),
                       fill=(255, 255, 255))
        draw.text((pad, y), line, fill=(20, 20, 20), font=font)
        y = box[3] + pad
    return np.asarray(image)


def _Caption(scenario, title):
    if title is not None:
        return title
    return scenario.description or (f"{scenario.cpg.gait} at "
                                    f"{scenario.speed_mps} m/s, "
                                    f"{scenario.terrain.kind}")


def _RenderFrames(renderer, logs, times, overlay, caption):
    """Yields (time, RGB frame) for each time."""
    if "plant_state" not in logs or "t" not in logs:
        raise ValueError("the logs need 't' and 'plant_state' (the full "
                         "plant state logged by RunScenario)")
    t_log, state = logs["t"], logs["plant_state"]
    q = renderer.Positions(t_log, state, times)
    poses = CameraPoses(renderer, t_log, state, times)
    font_px = max(10, renderer.height // 28)
    for k, t in enumerate(times):
        renderer.SetPositions(q[:, k])
        frame = renderer.Render(poses[k])
        if overlay:
            frame = _Overlay(frame, [caption, f"t = {t:5.2f} s"], font_px)
        yield t, frame


def _TempPath(path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.",
                               suffix=f".tmp{path.suffix}")
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    return Path(tmp)


def _WriteMp4(tmp, frames, fps, quality):
    import imageio.v2 as imageio
    writer = imageio.get_writer(
        str(tmp), format="FFMPEG", mode="I", fps=fps, codec="libx264",
        pixelformat="yuv420p", quality=quality, macro_block_size=2,
        ffmpeg_log_level="error", output_params=["-movflags", "+faststart"])
    n = 0
    try:
        for _, frame in frames:
            writer.append_data(frame)
            n += 1
    finally:
        writer.close()
    return n


def _GifDelaysMs(n, fps):
    """Frame delays (ms) in the GIF's 1/100 s steps whose running sum
    keeps to ``fps`` (30 fps: 30, 40, 30, 30, 40, ... ms)."""
    ticks = np.round(np.arange(n + 1) * 100.0 / fps).astype(int)
    return [int(d) * 10 for d in np.maximum(np.diff(ticks), 2)]


def _WriteGif(tmp, frames, fps, colors):
    """One palette for the whole GIF, from a sample of its frames: the
    colors stay put from frame to frame (no flicker) and the frames differ
    only where the scene moves, which GIF compresses well."""
    from PIL import Image
    rgb = [Image.fromarray(frame) for _, frame in frames]
    if not rgb:
        return 0
    sample = rgb[::max(1, len(rgb) // 8)][:8]
    strip = Image.new("RGB", (sample[0].width, sample[0].height * len(sample)))
    for k, image in enumerate(sample):
        strip.paste(image, (0, k * image.height))
    palette = strip.quantize(colors=colors, method=Image.Quantize.FASTOCTREE,
                             dither=Image.Dither.NONE)
    images = [image.quantize(palette=palette, dither=Image.Dither.NONE)
              for image in rgb]
    images[0].save(str(tmp), format="GIF", save_all=True,
                   append_images=images[1:],
                   duration=_GifDelaysMs(len(images), fps), loop=0,
                   optimize=True, disposal=1)
    return len(images)


# A GIF has no inter-frame compression beyond unchanged pixels: smaller
# frames, fewer of them and a small palette keep it to a few MB (MP4 is the
# format for full size).
GIF_DEFAULTS = {"fps": 15.0, "width": 400, "height": 300, "colors": 64}
MP4_DEFAULTS = {"fps": 30.0, "width": 640, "height": 480}


def RenderVideo(scenario, logs, path, fps: float | None = None,
                width: int | None = None, height: int | None = None,
                camera: CameraConfig | None = None,
                start_s: float | None = None, end_s: float | None = None,
                overlay: bool = True, title: str | None = None,
                quality: float = 7.0, gif_colors: int | None = None,
                progress=None) -> dict:
    """Renders the logged run of ``scenario`` to ``path`` (.mp4 or .gif).

    Args:
        scenario: The Scenario that produced ``logs`` (its robot, terrain
            and plant time step build the render-only plant).
        logs: ``RunResult.logs``: needs ``t`` and ``plant_state``.
        path: Output file; the extension picks the format (MP4 via
            imageio-ffmpeg, libx264, yuv420p; GIF via Pillow). Written
            atomically (temporary file in the same directory, renamed).
        fps: Frames per second; frames are resampled from the log times
            (default 30 for MP4, 15 for GIF).
        width, height: Image size (even for MP4, which yuv420p needs;
            default 640 × 480 for MP4, 400 × 300 for GIF).
        camera: CameraConfig; default CameraConfig().
        start_s, end_s: Render only this time window of the log.
        overlay: Draw the caption and the time in the top-left corner.
        title: Caption; default the scenario's description.
        quality: imageio's MP4 quality (0-10).
        gif_colors: Size of the GIF's palette (2-256, default 64).
        progress: Optional callable(done, total) after each frame.

    Returns:
        {"path", "format", "frames", "fps", "duration_s", "width",
        "height", "file_size_bytes", "render_time_s",
        "render_time_per_frame_s", "build_time_s", "wall_time_s"}.

    Raises:
        ValueError: an unknown extension, bad size or fps, or logs that do
            not fit the scenario.
    """
    wall = time.perf_counter()
    path = Path(path)
    fmt = VideoFormat(path)
    defaults = GIF_DEFAULTS if fmt == "gif" else MP4_DEFAULTS
    fps = defaults["fps"] if fps is None else fps
    width = defaults["width"] if width is None else width
    height = defaults["height"] if height is None else height
    gif_colors = GIF_DEFAULTS["colors"] if gif_colors is None else gif_colors
    _CheckSize(width, height, fps)
    if fmt == "mp4" and (width % 2 or height % 2):
        raise ValueError(f"an MP4 (yuv420p) needs even width and height, "
                         f"got {width}x{height}")
    if fmt == "gif" and fps > 50:
        raise ValueError(f"a GIF plays at most 50 fps (delays are in 1/100 s "
                         f"and viewers slow down shorter ones), got {fps}")
    if fmt == "gif" and not (isinstance(gif_colors, int)
                             and 2 <= gif_colors <= 256):
        raise ValueError(f"gif_colors must be an integer in [2, 256], got "
                         f"{gif_colors!r}")
    if not (IsNumber(quality) and 0 <= quality <= 10):
        raise ValueError(f"quality must be in [0, 10], got {quality!r}")
    times = FrameTimes(logs["t"], fps)
    if start_s is not None:
        times = times[times >= start_s - 1e-9]
    if end_s is not None:
        times = times[times <= end_s + 1e-9]
    if times.size == 0:
        raise ValueError(f"no frames in the window [{start_s}, {end_s}] s of "
                         f"the log [{logs['t'][0]}, {logs['t'][-1]}] s")
    build = time.perf_counter()
    renderer = VideoRenderer(scenario, width, height, camera)
    build_time = time.perf_counter() - build
    render_time = [0.0]

    def frames():
        gen = _RenderFrames(renderer, logs, times, overlay,
                            _Caption(scenario, title))
        done = 0
        while True:
            start = time.perf_counter()
            try:
                item = next(gen)
            except StopIteration:
                return
            render_time[0] += time.perf_counter() - start
            done += 1
            if progress is not None:
                progress(done, times.size)
            yield item

    tmp = _TempPath(path)
    try:
        if fmt == "mp4":
            n = _WriteMp4(tmp, frames(), fps, quality)
        else:
            n = _WriteGif(tmp, frames(), fps, gif_colors)
        os.replace(tmp, path)
    except BaseException:
        try:
            tmp.unlink()
        except FileNotFoundError:
            pass
        raise
    return {
        "path": str(path),
        "format": fmt,
        "frames": n,
        "fps": float(fps),
        "duration_s": n / float(fps),
        "width": int(width),
        "height": int(height),
        "file_size_bytes": path.stat().st_size,
        "render_time_s": render_time[0],
        "render_time_per_frame_s": render_time[0] / max(n, 1),
        "build_time_s": build_time,
        "wall_time_s": time.perf_counter() - wall,
    }


def SaveFrame(scenario, logs, time_s: float, path_png, width: int = 640,
              height: int = 480, camera: CameraConfig | None = None,
              overlay: bool = True, title: str | None = None) -> dict:
    """Writes the frame at ``time_s`` (clamped to the log) as a PNG,
    atomically, with the same camera as ``RenderVideo``.

    Returns:
        {"path", "time_s", "width", "height", "file_size_bytes",
        "render_time_s"}.
    """
    from PIL import Image
    path = Path(path_png)
    if path.suffix.lower() != ".png":
        raise ValueError(f"SaveFrame writes a PNG; {str(path)!r} must end "
                         f"in .png")
    _CheckSize(width, height)
    if not IsNumber(time_s):
        raise ValueError(f"time_s must be finite, got {time_s!r}")
    t_log = np.asarray(logs["t"], dtype=float)
    if t_log.size == 0:
        raise ValueError("the logs have no samples (logs['t'] is empty)")
    t = float(np.clip(time_s, t_log[0], t_log[-1]))
    renderer = VideoRenderer(scenario, width, height, camera)
    start = time.perf_counter()
    (_, frame), = _RenderFrames(renderer, logs, np.array([t]), overlay,
                                _Caption(scenario, title))
    render_time = time.perf_counter() - start
    tmp = _TempPath(path)
    try:
        Image.fromarray(frame).save(str(tmp), format="PNG")
        os.replace(tmp, path)
    except BaseException:
        try:
            tmp.unlink()
        except FileNotFoundError:
            pass
        raise
    return {"path": str(path), "time_s": t, "width": int(width),
            "height": int(height), "file_size_bytes": path.stat().st_size,
            "render_time_s": render_time}
