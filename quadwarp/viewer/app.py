"""The viser viewer: terrain, all robots, the chosen robot's 3-layer map, trajectory, goal and danger points."""

from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..recording import Recording, load_recording
from ..terrain.scene import Scene, load_scene
from .geometry import (
    PREDICTED_COLOUR,
    TRUNK_ABOVE_GROUND_M,
    TRUNK_SIZE_M,
    body_to_world,
    box_mesh,
    danger_colours,
    height_colours,
    layer_colour,
    map_layer_points,
    occupancy_points,
    xyzw_to_wxyz,
)
from .sources import ViewSource, read_metrics, resolve_source

ROBOT_COLOUR = (40, 40, 60)
SELECTED_COLOUR = (255, 200, 0)
GROUND_LOW, GROUND_HIGH = np.array([90, 110, 80]), np.array([200, 190, 160])
BOX_COLOUR = (190, 150, 100)
AUGMENTATION_COLOUR = (220, 70, 200)
LAYER_NAMES = {0: "ground (green)", 1: "overhang bottom (white)", 2: "overhang top (blue)"}


class Viewer:
    """A viser server showing a scene, a recording (or live frames) and training metrics.

    Drive it from code (``load_scene``, ``load_recording``, ``set_frame``, ``select_robot``, ``push_frame``) or from
    the browser GUI; both go through the same methods. ``handles`` holds the viser scene handles by name.
    """

    def __init__(self, host: str = "127.0.0.1", port: int = 8080, verbose: bool = False,
                 max_live_frames: int = 1000) -> None:
        import viser

        self.server = viser.ViserServer(host=host, port=port, verbose=verbose)
        self.server.scene.set_up_direction("+z")
        self.scene: Scene | None = None
        self.recording: Recording | None = None
        self.frame = 0
        """Step of the recording on show."""
        self.robot = 0
        """Index of the selected robot."""
        self.playing = False
        self.handles: dict[str, Any] = {}
        """viser scene handles: ``ground``, ``boxes``, ``augmentation``, ``robots``, ``goals``, ``goal``,
        ``trajectory``, ``map/layer{k}``, ``danger``."""
        self.max_live_frames = max_live_frames
        self._live: dict[str, list] | None = None
        self._lock = threading.RLock()
        self._stop = threading.Event()
        self._build_gui()
        self._player = threading.Thread(target=self._play_loop, name="quadwarp-viewer-play", daemon=True)
        self._player.start()

    # lifecycle ----------------------------------------------------------------------------------

    @property
    def url(self) -> str:
        """The page address."""
        return f"http://{self.server.get_host()}:{self.server.get_port()}"

    def close(self) -> None:
        """Stop playback and the server."""
        self._stop.set()
        self._player.join(timeout=2.0)
        self.server.stop()

    def serve(self, exit_after: float | None = None) -> None:
        """Block until Ctrl-C (or ``exit_after`` seconds), then close."""
        try:
            deadline = None if exit_after is None else time.monotonic() + exit_after
            while deadline is None or time.monotonic() < deadline:
                time.sleep(0.1 if deadline is None else max(0.0, min(0.1, deadline - time.monotonic())))
        finally:
            self.close()

    # loading ------------------------------------------------------------------------------------

    def open(self, path: str | Path) -> ViewSource:
        """Show a scene file, recording or run folder (the newest recording plus metrics; a folder with several
        recordings gets a "Recording" dropdown, see :meth:`select_recording`)."""
        src = resolve_source(path)
        # a recording in a subfolder of its own (the demo's walk/) has its own scene; the others the folder's
        own = lambda r: r.parent not in (src.run_dir, src.run_dir / "recordings")  # noqa: E731
        self._recordings = {str(r.relative_to(src.run_dir)): (r, None if own(r) else src.scene)
                            for r in src.recordings}
        self._syncing = True
        try:
            if len(self._recordings) > 1:
                self._gui_recording.options = tuple(self._recordings)
                self._gui_recording.value = next(k for k, v in self._recordings.items() if v[0] == src.recording)
            self._gui_recording.visible = len(self._recordings) > 1
        finally:
            self._syncing = False
        if src.recording is not None:
            scenes = dict(self._recordings.values())
            self.load_recording(src.recording, scene=scenes.get(src.recording, src.scene))
        elif src.scene is not None:
            self.load_scene(src.scene)
        if src.metrics is not None:
            self.load_metrics(src.metrics)
        return src

    def select_recording(self, name: str) -> None:
        """Show another recording of the opened folder, by its path relative to the folder (with its own scene)."""
        if name not in self._recordings:
            raise KeyError(f"no recording {name!r} in the opened folder (have: {', '.join(self._recordings)})")
        self.load_recording(*self._recordings[name])
        self._syncing = True
        try:
            self._gui_recording.value = name
        finally:
            self._syncing = False

    def load_scene(self, scene: Scene | str | Path) -> None:
        """Draw the terrain: height field coloured by height, boxes, augmentation boxes in another colour."""
        import trimesh

        from ..terrain.mesh import box_triangles, heightfield_triangles

        scene = load_scene(scene) if not isinstance(scene, Scene) else scene
        with self._lock:
            self.scene = scene
            for name in ("ground", "boxes", "augmentation"):
                if name in self.handles:
                    self.handles.pop(name).remove()
            verts, faces = heightfield_triangles(scene)
            z = verts[:, 2]
            frac = (z - z.min()) / max(float(np.ptp(z)), 1e-6)
            colours = (GROUND_LOW * (1 - frac[:, None]) + GROUND_HIGH * frac[:, None]).astype(np.uint8)
            ground = trimesh.Trimesh(verts, faces, vertex_colors=np.c_[colours, np.full(len(z), 255, np.uint8)],
                                     process=False)
            self.handles["ground"] = self.server.scene.add_mesh_trimesh("/terrain/ground", ground)
            boxes = scene.boxes
            for name, mask, colour in (("boxes", ~boxes.augmentation, BOX_COLOUR),
                                       ("augmentation", boxes.augmentation, AUGMENTATION_COLOUR)):
                if mask.any():
                    part = Scene(scene.heightfield, boxes.select(mask))
                    bv, bf = box_triangles(part)
                    self.handles[name] = self.server.scene.add_mesh_simple(
                        f"/terrain/{name}", bv.astype(np.float32), bf.astype(np.uint32), color=colour,
                        flat_shading=True)
            x0, y0, x1, y1 = scene.heightfield.extent
            centre = np.array([(x0 + x1) / 2, (y0 + y1) / 2, float(scene.heightfield.heights.mean())])
            span = max(x1 - x0, y1 - y0)
            self.server.initial_camera.look_at = centre
            self.server.initial_camera.position = centre + np.array([-0.35 * span, -0.55 * span, 0.45 * span])

    def load_recording(self, rec: Recording | str | Path, scene: Scene | str | Path | None = None) -> None:
        """Show a recording (its own scene unless ``scene`` is given) from step 0, robot 0 selected."""
        rec = load_recording(rec) if not isinstance(rec, Recording) else rec
        if scene is None:
            scene = rec.load_scene()
        with self._lock:
            if scene is not None:
                self.load_scene(scene)
            self._set_recording(rec)
            self.set_frame(0)

    def load_metrics(self, path: str | Path) -> list[str]:
        """Plot every numeric column of a metrics CSV against ``iteration`` (uPlot); returns the columns."""
        from viser import uplot

        cols = read_metrics(path)
        it = cols.pop("iteration")
        for h in self._gui_metrics:
            h.remove()
        self._gui_metrics = []
        with self._metrics_folder:
            if not cols:
                self._gui_metrics.append(self.server.gui.add_markdown(f"`{Path(path).name}`: no numeric columns"))
            for name, y in cols.items():
                ok = np.isfinite(y)
                self._gui_metrics.append(self.server.gui.add_uplot(
                    data=(it[ok], y[ok]),
                    series=(uplot.Series(label="iteration"), uplot.Series(label=name, stroke="#3b82f6", width=2)),
                    scales={"x": uplot.Scale(time=False)}, title=name, aspect=2.0))
        self.metrics = cols
        return list(cols)

    # live stream --------------------------------------------------------------------------------

    def push_frame(self, poses: np.ndarray, map: np.ndarray | None = None, goals: np.ndarray | None = None,
                   p_danger: np.ndarray | None = None, dt: float = 0.02, map_spec: dict | None = None,
                   pose_z: str = "base") -> None:
        """Append a live frame and show it. ``poses`` (B, 7) or (B, 4); ``map`` (L, NX, NY) of the selected
        robot or (R, L, NX, NY) of robots 0..R-1; ``goals`` (B, 3); ``p_danger`` (B,). Keeps the last
        ``max_live_frames`` frames so the slider can scrub back."""
        poses = np.asarray(poses, np.float32)
        with self._lock:
            if self._live is None or (self._live["poses"] and self._live["poses"][-1].shape != poses.shape):
                self._live = {"poses": [], "maps": [], "p_danger": [], "goals": None}
            live = self._live
            live["poses"].append(poses)
            if goals is not None:
                live["goals"] = np.asarray(goals, np.float32)
            if map is not None:
                m = np.asarray(map, np.float32)
                live["maps"].append(m[None] if m.ndim == 3 else m)
            if p_danger is not None:
                live["p_danger"].append(np.asarray(p_danger, np.float32))
            for key in ("poses", "maps", "p_danger"):
                del live[key][:-self.max_live_frames]
            t = len(live["poses"])
            goal = live["goals"] if live["goals"] is not None else np.zeros((poses.shape[0], 3), np.float32)
            maps = np.stack(live["maps"]) if len(live["maps"]) == t else None
            spec = map_spec or (self.recording.map_spec if self.recording is not None else None)
            if maps is not None and spec is None:
                spec = {"size": [maps.shape[3] * 0.1, maps.shape[4] * 0.1], "resolution": 0.1, "layers": maps.shape[2]}
            rec = Recording(dt=dt, poses=np.stack(live["poses"]), goals=goal, maps=maps, pose_z=pose_z,
                            map_spec=spec or {"size": [2.0, 1.0], "resolution": 0.1, "layers": 3},
                            p_danger=np.stack(live["p_danger"]) if len(live["p_danger"]) == t else None,
                            danger_points=None if self.recording is None else self.recording.danger_points)
            self._set_recording(rec, keep_view=True)
            self.set_frame(t - 1)

    # view state ---------------------------------------------------------------------------------

    def set_frame(self, t: int) -> int:
        """Show step ``t`` (clamped to the recording); returns the step shown."""
        with self._lock:
            rec = self.recording
            if rec is None:
                return 0
            t = int(np.clip(int(t), 0, rec.num_steps - 1))
            self.frame = t
            self._syncing = True
            try:
                self._gui_step.value = t
            finally:
                self._syncing = False
            self._draw_frame()
            return t

    def select_robot(self, i: int) -> int:
        """Select robot ``i`` (its map, trajectory, goal and danger points are drawn); returns it."""
        with self._lock:
            rec = self.recording
            if rec is None:
                return 0
            i = int(i)
            if not 0 <= i < rec.num_robots:
                raise IndexError(f"robot {i}: the recording has robots 0..{rec.num_robots - 1}")
            self.robot = i
            self._syncing = True
            try:
                self._gui_robot.value = str(i)
            finally:
                self._syncing = False
            self._draw_robot()
            self._draw_frame()
            return i

    def set_playing(self, playing: bool) -> None:
        """Start or stop playback (wraps around at the end)."""
        self.playing = bool(playing)
        self._gui_play.label = "Pause" if self.playing else "Play"
        self._gui_play.icon = None

    def focus_robot(self, distance_m: float = 3.0) -> None:
        """Point every connected browser's camera at the selected robot, from behind and above."""
        rec = self.recording
        if rec is None:
            return
        x, y, z = (float(v) for v in self._trunk_positions(self.frame)[self.robot])
        yaw = float(rec.yaws()[self.frame, self.robot])
        target = np.array([x, y, z])
        eye = target + distance_m * np.array([-np.cos(yaw) * 0.8, -np.sin(yaw) * 0.8, 0.6])
        for client in self.server.get_clients().values():
            with client.atomic():
                client.camera.position = eye
                client.camera.look_at = target

    def set_overlay_visible(self, key: str, visible: bool) -> None:
        """Show or hide the selected robot's occupancy grid (``occupancy``) or compressor output (``predicted``)."""
        cb = self._gui_overlays.get(key)
        if cb is not None and cb.value != visible:
            cb.value = bool(visible)
        h = self.handles.get(key)
        if h is not None:
            h.visible = bool(visible) and self._map_shown

    def set_layer_visible(self, layer: int, visible: bool) -> None:
        """Show or hide one map layer."""
        self._layer_visible[layer] = bool(visible)
        if self._gui_layers and layer < len(self._gui_layers) and self._gui_layers[layer].value != visible:
            self._gui_layers[layer].value = bool(visible)
        h = self.handles.get(f"map/layer{layer}")
        if h is not None:
            h.visible = bool(visible) and self._map_shown and f"map/layer{layer}" not in self._empty_layers

    # internals ----------------------------------------------------------------------------------

    def _build_gui(self) -> None:
        gui = self.server.gui
        self._syncing = False
        self._layer_visible: dict[int, bool] = {}
        self._gui_layers: list = []
        self._gui_overlays: dict = {}
        self._gui_metrics: list = []
        self._map_shown = False
        self._empty_layers: set[str] = set()
        self.metrics: dict[str, np.ndarray] = {}
        self._recordings: dict[str, tuple[Path, Path | None]] = {}
        """Recordings of the opened folder by relative path: (file, scene file or None for its own)."""
        with gui.add_folder("Playback"):
            self._gui_recording = gui.add_dropdown("Recording", options=("-",), initial_value="-", visible=False)
            self._gui_robot = gui.add_dropdown("Robot", options=("0",), initial_value="0")
            self._gui_play = gui.add_button("Play")
            self._gui_step = gui.add_slider("Step", min=0, max=1, step=1, initial_value=0)
            self._gui_speed = gui.add_slider("Speed", min=0.1, max=5.0, step=0.1, initial_value=1.0)
            self._gui_focus = gui.add_button("Focus robot")
            self._gui_info = gui.add_markdown("No recording loaded.")
        self._layers_folder = gui.add_folder("Map layers")
        self._metrics_folder = gui.add_folder("Training metrics")

        @self._gui_recording.on_update
        def _(_) -> None:
            if not self._syncing and self._gui_recording.value in self._recordings:
                self.select_recording(self._gui_recording.value)

        @self._gui_robot.on_update
        def _(_) -> None:
            if not self._syncing:
                self.select_robot(int(self._gui_robot.value))

        @self._gui_play.on_click
        def _(_) -> None:
            self.set_playing(not self.playing)

        @self._gui_focus.on_click
        def _(_) -> None:
            self.focus_robot()

        @self._gui_step.on_update
        def _(_) -> None:
            if not self._syncing:
                self.set_frame(int(self._gui_step.value))

    def _set_recording(self, rec: Recording, keep_view: bool = False) -> None:
        new_shape = self.recording is None or self.recording.num_robots != rec.num_robots
        self.recording = rec
        if not keep_view:
            self.frame, self.robot = 0, 0
        self._syncing = True
        try:
            self._gui_step.max = max(rec.num_steps - 1, 1)
            if new_shape or not keep_view:
                self._gui_robot.options = tuple(str(i) for i in range(rec.num_robots))
                self._gui_robot.value = str(self.robot)
        finally:
            self._syncing = False
        if new_shape or not keep_view or "robots" not in self.handles:
            if "robots" in self.handles:
                self.handles.pop("robots").remove()
            verts, faces = box_mesh(TRUNK_SIZE_M)
            b = rec.num_robots
            self.handles["robots"] = self.server.scene.add_batched_meshes_simple(
                "/robots", verts, faces, batched_wxyzs=np.tile([1.0, 0, 0, 0], (b, 1)),
                batched_positions=np.zeros((b, 3)), batched_colors=self._robot_colours(), lod="off")
        layers = int(rec.map_spec["layers"]) if rec.maps is not None else 0
        if layers != len(self._gui_layers):
            for h in self._gui_layers:
                h.remove()
            self._gui_layers = []
            with self._layers_folder:
                for k in range(layers):
                    cb = self.server.gui.add_checkbox(f"Layer {k}: {LAYER_NAMES.get(k, 'overhang')}",
                                                      initial_value=self._layer_visible.get(k, True))
                    cb.on_update(lambda _, k=k, cb=cb: self.set_layer_visible(k, cb.value))
                    self._gui_layers.append(cb)
                    self._layer_visible.setdefault(k, True)
        for k in list(self.handles):
            if k.startswith("map/layer") and int(k[len("map/layer"):]) >= layers:
                self.handles.pop(k).remove()
        for key, label, present in (("occupancy", "Occupancy grid (rainbow)", rec.occupancy is not None),
                                    ("predicted", "Compressor output (orange)", rec.predicted_maps is not None)):
            if present and key not in self._gui_overlays:
                with self._layers_folder:
                    cb = self.server.gui.add_checkbox(label, initial_value=True)
                cb.on_update(lambda _, key=key, cb=cb: self.set_overlay_visible(key, cb.value))
                self._gui_overlays[key] = cb
            elif not present and key in self._gui_overlays:
                self._gui_overlays.pop(key).remove()
                if key in self.handles:
                    self.handles.pop(key).remove()
        if rec.danger_points is not None and "danger" not in self.handles:
            n = len(rec.danger_points)
            self.handles["danger"] = self.server.scene.add_point_cloud(
                "/selected/danger", np.zeros((n, 3), np.float32), np.zeros((n, 3), np.uint8), point_size=0.04,
                point_shape="diamond")
        goals = rec.goals_at(self.frame)
        self.handles["goals"] = self.server.scene.add_point_cloud(
            "/goals", goals.astype(np.float32) + [0, 0, 0.05], (230, 50, 50), point_size=0.15, point_shape="circle")
        self.frame = min(self.frame, rec.num_steps - 1)
        self._draw_robot()

    def _robot_colours(self) -> np.ndarray:
        b = self.recording.num_robots
        c = np.tile(np.array(ROBOT_COLOUR, np.uint8), (b, 1))
        c[self.robot] = SELECTED_COLOUR
        return c

    def _trunk_positions(self, t: int) -> np.ndarray:
        pos = self.recording.positions()[t].astype(np.float32).copy()
        if self.recording.pose_z == "ground":
            pos[:, 2] += TRUNK_ABOVE_GROUND_M
        return pos

    def _draw_robot(self) -> None:
        """Per-robot drawings that do not change with the frame: trajectory line and colours."""
        rec, i = self.recording, self.robot
        self.handles["robots"].batched_colors = self._robot_colours()
        path = rec.positions()[:, i].astype(np.float32) + [0, 0, 0.05]
        if len(path) >= 2:
            segs = np.stack([path[:-1], path[1:]], 1)
            self.handles["trajectory"] = self.server.scene.add_line_segments(
                "/selected/trajectory", segs, (255, 200, 0), thickness=0.03)
        elif "trajectory" in self.handles:
            self.handles.pop("trajectory").remove()

    def _draw_frame(self) -> None:
        rec, t, i = self.recording, self.frame, self.robot
        robots = self.handles["robots"]
        robots.batched_positions = self._trunk_positions(t)
        robots.batched_wxyzs = xyzw_to_wxyz(rec.quats_xyzw()[t]).astype(np.float32)
        goal = rec.goals_at(t)[i].astype(np.float32)
        self.handles["goals"].points = rec.goals_at(t).astype(np.float32) + [0, 0, 0.05]
        if "goal" not in self.handles:
            self.handles["goal"] = self.server.scene.add_icosphere("/selected/goal", radius=0.2, color=(230, 30, 30))
        self.handles["goal"].position = goal + [0, 0, 0.2]
        x, y, z = (float(v) for v in rec.positions()[t, i])
        yaw = float(rec.yaws()[t, i])
        ground_z = z if rec.pose_z == "ground" else z - TRUNK_ABOVE_GROUND_M
        m = rec.map_index(i)
        self._map_shown = m is not None
        if m is not None:
            for k, pts in enumerate(map_layer_points(rec.maps[t, m], rec.map_spec, x, y, yaw)):
                self._set_points(f"map/layer{k}", f"/selected/map/layer{k}", pts, layer_colour(k),
                                 self._layer_visible.get(k, True))
            self._draw_perception(t, m, x, y, yaw)
        else:
            for k in list(self.handles):
                if k.startswith("map/layer") or k in ("occupancy", "predicted"):
                    self.handles[k].visible = False
        if "danger" in self.handles:
            pts = rec.danger_points
            xy = body_to_world(pts, x, y, yaw)
            self.handles["danger"].points = np.c_[xy, np.full(len(pts), ground_z + 0.03)].astype(np.float32)
            if rec.danger_scores is not None:
                colours = danger_colours(rec.danger_scores[t, i])
            else:
                colours = danger_colours(np.full(len(pts), rec.p_danger[t, i] if rec.p_danger is not None else 0.0))
            self.handles["danger"].colors = colours
        info = [f"**step** {t} / {rec.num_steps - 1} (t = {t * rec.dt:.2f} s), **robot** {i} of {rec.num_robots}",
                f"goal distance {np.linalg.norm(goal[:2] - [x, y]):.2f} m"]
        if rec.p_danger is not None:
            info.append(f"p_danger {rec.p_danger[t, i]:.2f}")
        if m is None:
            info.append("no map recorded for this robot")
        done = [e for e in rec.events if e["robot"] == i and e["step"] <= t]
        if done:
            info.append(f"last event: {done[-1]['kind']} at step {done[-1]['step']}")
        self._gui_info.content = "  \n".join(info)

    def _draw_perception(self, t: int, m: int, x: float, y: float, yaw: float) -> None:
        """The occupancy voxels and the compressor's layers of map slot ``m`` at step ``t``, where recorded."""
        rec = self.recording
        shown = {k: cb.value for k, cb in self._gui_overlays.items()}
        if rec.occupancy is not None:
            z_ref = float(rec.occupancy_z_ref[t, m])
            pts = occupancy_points(rec.occupancy[t, m], rec.occupancy_spec, z_ref, x, y, yaw)
            top = z_ref + rec.occupancy.shape[2] * float(rec.occupancy_spec["bin_height"])
            self._set_points("occupancy", "/selected/occupancy", pts, None, shown.get("occupancy", True),
                             colours=height_colours(pts[:, 2], z_ref + 0.7, min(top, z_ref + 2.5)), size=0.04)
        if rec.predicted_maps is not None:
            pts = np.concatenate(map_layer_points(rec.predicted_maps[t, m], rec.map_spec, x, y, yaw))
            self._set_points("predicted", "/selected/predicted", pts, PREDICTED_COLOUR, shown.get("predicted", True),
                             size=0.045)

    def _set_points(self, key: str, name: str, pts: np.ndarray, colour, visible: bool,
                    colours: np.ndarray | None = None, size: float = 0.06) -> None:
        self._empty_layers.discard(key)
        if len(pts) == 0:  # an empty layer: no overhang in view
            pts = np.zeros((1, 3), np.float32)
            visible = False
            self._empty_layers.add(key)
        if colours is None or len(colours) != len(pts):
            colours = np.tile(np.array(colour or (200, 200, 200), np.uint8), (len(pts), 1))
        h = self.handles.get(key)
        if h is None:
            self.handles[key] = h = self.server.scene.add_point_cloud(name, pts, colours, point_size=size,
                                                                      point_shape="circle")
        else:
            h.points = pts
            h.colors = colours
        h.visible = visible

    def _play_loop(self) -> None:
        carry, tick = 0.0, 0.05
        while not self._stop.wait(tick):
            rec = self.recording
            if not self.playing or rec is None or self._live is not None:
                continue
            carry += tick * float(self._gui_speed.value) / rec.dt
            step, carry = int(carry), carry - int(carry)
            if step:
                self.set_frame((self.frame + step) % rec.num_steps)
