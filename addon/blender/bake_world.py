""" "Bake for this world": the world's radiance -> the environment terms -> tagged Blender images.

``bake_world(scene)`` (used by the operator and by ``python -m addon bake``):
  1. the world's radiance as an equirect array (world.py: image read directly, plain colour,
     or a Cycles render of any other world);
  2. the plan of what the scene's Imageworks materials need (addon.core.scene_needs);
  3. the numpy bake (addon.core.env.bake.bake_environment), progress through the window
     manager's progress bar and, in background mode, ``[imageworks-ibl]`` lines on stderr;
  4. new Non-Color float32 images with temporary names (datablocks.py), packed or saved as
     OpenEXR beside the .blend (``world.imageworks_ibl.storage``), then swapped in for the
     world's previous bake at the very end: any failure before the swap removes the new images
     and leaves the previous bake as it was.

Image keys (the tag's "role") and the layout are those of addon.core.node_images for the
pruned bake (env:spec_atlas + env:spec_dir, env:M, env:Q); a plan without the diffuse term
stores no env:Q (layout "diffuse": None, "terms": ["single", "multiple"]). The layout JSON
stored on the world (``layout_json``) is what the node group builder takes;
``connect_node_group`` (world_nodes.py) builds or re-points the `Imageworks IBL` group with only
the layout's terms (no Q branch without Q) and keeps every material's input values and links
when the layout (so the group) changes.

Materials changed after the bake (issue 5): ``bake_coverage(scene)`` compares the stored plan
with the scene's materials now (scene_needs.uncovered); the world panel shows its messages
(e.g. "the bake has no diffuse term, but ... has diffuse albedo: rebake the world") and the
material panel those for its material. Such a material renders without the missing term (no
lookup into an image that is not there) until the world is baked again.

Settings and status live in ``bpy.types.World.imageworks_ibl`` (IMAGEWORKS_IBL_WorldSettings).
A world from a linked library is read-only: it is baked with the default storage (pack) and
its status is kept in the images' tags only.
"""

from __future__ import annotations

import dataclasses
import json
import queue
import sys
import threading
import time

import bpy
import numpy as np
from bpy.props import BoolProperty, EnumProperty, IntProperty, StringProperty

from ..core import exr, scene_needs
from ..core.env import bake as env_bake
from ..core.env.hdri import HdriError
from . import compat, datablocks, specs, world_nodes
from . import world as world_mod

PROP_NAME = "imageworks_ibl"
#: Group nodes whose node tree name starts with this are Imageworks materials.
GROUP_PREFIX = "Imageworks"
#: Input sockets of the Imageworks group read for the plan (issue 4's interface).
SOCKETS = {
    "albedo": "Base Color",
    "reflectivity": "Reflectivity",
    "edgetint": "Edge Tint",
    "roughness": "Roughness",
}


class BakeError(RuntimeError):
    """The bake failed; the previous bake (if any) is left in place."""


# --------------------------------------------------------------------------- materials


def _animated_paths(tree):
    """Data paths of the node tree that a driver or an action animates."""
    ad = getattr(tree, "animation_data", None)
    if ad is None:
        return set()
    paths = {fc.data_path for fc in ad.drivers}
    action = getattr(ad, "action", None)
    if action is not None:
        try:
            paths.update(fc.data_path for fc in action.fcurves)
        except AttributeError:  # 5.0 layered actions: treat the whole tree as animated
            paths.add("*")
    return paths


def _socket_param(node, socket_name, animated):
    sock = node.inputs.get(socket_name)
    if sock is None:
        return "default"
    path = f'nodes["{node.name}"].inputs[{list(node.inputs).index(sock)}].default_value'
    if sock.is_linked or "*" in animated or path in animated:
        return None
    value = sock.default_value
    return float(value) if isinstance(value, float) else tuple(value)[:3]


def imageworks_nodes(material):
    """Group nodes of the material whose node group name starts with GROUP_PREFIX."""
    tree = getattr(material, "node_tree", None)
    if tree is None:
        return []
    return [
        n
        for n in tree.nodes
        if n.type == "GROUP"
        and n.node_tree is not None
        and n.node_tree.name.startswith(GROUP_PREFIX)
        and not n.mute
    ]


def scene_materials(scene):
    """MaterialParams of every Imageworks group node in the materials the scene's objects use."""
    mats, seen = [], set()
    for obj in scene.objects:
        for slot in getattr(obj, "material_slots", ()):
            mat = slot.material
            if mat is None or mat.name_full in seen:
                continue
            seen.add(mat.name_full)
            mats.extend(material_params(mat))
    return mats


# --------------------------------------------------------------------------- images


def env_arrays(result, plan):
    """The node group's environment images for a bake: scene_needs.node_arrays (bpy-free)."""
    return scene_needs.node_arrays(result)


def _display_name(world_name, key):
    short = key.replace("env:", "").replace(":", " ")
    return f"{datablocks.PREFIX}{world_name} {short}"


def baked_images(world):
    """{key: image} of the world's current bake (images tagged for this world)."""
    owner = world.name_full
    return {datablocks.tag_of(im)["role"]: im for im in datablocks.owned(bpy.data.images, owner)}


# --------------------------------------------------------------------------- the bake


class _Progress:
    """Window-manager progress bar plus, in background mode, lines on stderr."""

    def __init__(self, wm, total, echo=None):
        self.wm, self.total, self.done = wm, max(int(total), 1), 0
        self.echo = bpy.app.background if echo is None else echo
        if self.wm is not None:
            self.wm.progress_begin(0, self.total)

    def __call__(self, message):
        self.done = min(self.done + 1, self.total)
        if self.wm is not None:
            self.wm.progress_update(self.done)
        if self.echo:
            print(f"[imageworks-ibl] {message}", file=sys.stderr, flush=True)

    def end(self):
        if self.wm is not None:
            self.wm.progress_end()


#: World quality (EnumProperty identifiers) -> node_groups/imageworks_ibl.LOOKUPS.
QUALITY = {
    "LOBE": "lobe",
    "LIGHTS": "lights",
    "FITTED": "fitted",
    "DOMINANT": "dominant",
    "REFLECTION": "reflection",
}
#: Lights extracted for the "lights" rung (addon.core.env.bake.DEFAULT_LIGHTS).
LIGHTS_MAX = env_bake.DEFAULT_LIGHTS


def quality_lookup(settings):
    """The node-group lookup of a world's quality setting (None: the default rung)."""
    from .specs import package

    q = getattr(settings, "quality", None) if settings is not None else None
    return QUALITY.get(q, package().imageworks_ibl.DEFAULT_LOOKUP)


def _settings(world):
    s = getattr(world, PROP_NAME, None)
    return None if world.library is not None else s


@dataclasses.dataclass
class BakeJob:
    """One bake in three phases: prepare (bpy, main thread), compute (numpy only, any thread),
    apply (bpy, main thread). ``bake_world`` runs all three; the modal operator runs compute
    on a worker thread."""

    world: object
    owner: str
    storage: str
    plan: object
    config: object
    radiance: np.ndarray
    source: object
    t0: float
    result: object = None
    t_bake: float = 0.0
    error: BaseException | None = None
    lookup: str | None = None

    @property
    def steps(self):
        """Progress messages compute() emits (for a progress bar's range)."""
        return 3 + len(self.plan.specular_keep)


def _fail(world, exc):
    """Record a failure on the world and raise WorldError / BakeError."""
    settings = _settings(world) if world is not None else None
    if settings is not None:
        try:
            settings.status = f"FAILED: {exc}"[:1000]
        except (ReferenceError, AttributeError):
            pass
    if isinstance(exc, (world_mod.WorldError, BakeError)):
        raise exc
    raise BakeError(str(exc)) from exc


_ERRORS = (world_mod.WorldError, HdriError, ValueError, RuntimeError, OSError)


def prepare(scene, world=None, storage=None, render_size=None, samples=None, progress=None):
    """Phase 1 (bpy): the world's radiance and the plan. Raises WorldError / BakeError."""
    world = scene.world if world is None else world
    if world is None:
        raise world_mod.WorldError(
            f"scene {scene.name!r} has no world: add one in Properties > World"
        )
    t0 = time.perf_counter()
    settings = _settings(world)
    if storage is None:
        storage = settings.storage if settings is not None else "PACK"
    if render_size is None:
        w = settings.render_width if settings is not None else world_mod.RENDER_SIZE[0]
        render_size = (int(w), int(w) // 2)
    if samples is None:
        samples = settings.render_samples if settings is not None else world_mod.RENDER_SAMPLES
    try:
        if storage not in ("PACK", "SAVE"):
            raise BakeError(f"storage must be 'PACK' or 'SAVE', got {storage!r}")
        if storage == "SAVE" and not bpy.data.filepath:
            raise BakeError("'Save beside the .blend' needs a saved .blend: save it first")
        lookup = quality_lookup(settings)
        plan = scene_needs.plan_bake(scene_materials(scene), lookup=lookup)
        if progress:
            progress(f"reading world {world.name!r}")
        radiance, source = world_mod.world_radiance(scene, world, render_size, samples)
        if not np.any(np.isfinite(radiance)):
            raise BakeError(f"world {world.name!r}: no finite pixel in its radiance")
    except _ERRORS as exc:
        _fail(world, exc)
    if progress:
        progress(source.describe())
        progress("plan: " + plan.summary())
    cfg = plan.config(scene_needs.DEFAULT)
    if lookup in ("lights", "lobe"):
        cfg = dataclasses.replace(cfg, lights_max=LIGHTS_MAX)
    return BakeJob(world, world.name_full, storage, plan, cfg, radiance, source, t0, lookup=lookup)


def compute(job, progress=None):
    """Phase 2 (numpy only, no bpy: safe on a worker thread). Stores job.result or job.error."""
    try:
        t1 = time.perf_counter()
        job.result = env_bake.bake_environment(job.radiance, job.config, progress=progress)
        job.t_bake = time.perf_counter() - t1
    except (HdriError, ValueError, RuntimeError, OSError, MemoryError) as exc:
        job.error = exc
    return job


def apply(job):
    """Phase 3 (bpy): new tagged images, then the swap; returns the summary dict."""
    world, owner, storage = job.world, job.owner, job.storage
    if job.error is not None:
        _fail(world, job.error)
    new_images = []
    try:
        arrays, layout, baked = env_arrays(job.result, job.plan)
        layout["lookup"] = job.lookup or quality_lookup(None)
        bake_id = f"{int(time.time() * 1000) % 10**10:010d}"
        checksum = exr.array_sha256(job.radiance)
        keys = list(arrays)
        final = [
            datablocks.free_name(bpy.data.images, _display_name(world.name, key), owner)
            for key in keys
        ]
        for key, name in zip(keys, final, strict=True):
            tag = {"owner": owner, "role": key, "bake": bake_id, "source_sha256": checksum}
            tag["layout"] = json.dumps(layout, sort_keys=True)
            im = datablocks.new_float_image(
                f"{datablocks.PREFIX}tmp {bake_id} {key}", arrays[key], tag, pack=storage == "PACK"
            )
            new_images.append(im)
            if storage == "SAVE":
                datablocks.save_beside_blend(im, fname=bpy.path.clean_name(name) + ".exr")
    except (*_ERRORS, ReferenceError) as exc:
        datablocks.discard(new_images)
        _fail(world, exc)
    images = datablocks.swap_in(owner, new_images, final)
    nbytes = int(sum(a.nbytes for a in arrays.values()))
    plan = job.plan
    summary = {
        "world": world.name,
        "source": job.source.describe(),
        "source_kind": job.source.kind,
        "plan": plan.to_json(),
        "plan_summary": plan.summary(),
        "layout": layout,
        "images": {k: im.name for k, im in images.items()},
        "bytes": nbytes,
        "baked": baked,
        "baked_bytes": int(job.result.nbytes()),
        "bake_seconds": round(job.t_bake, 4),
        "total_seconds": round(time.perf_counter() - job.t0, 4),
        "storage": storage,
        "source_sha256": checksum,
        "bake_id": bake_id,
    }
    settings = _settings(world)
    if settings is not None:
        settings.status = (
            f"OK: {len(images)} images, {nbytes / 2**20:.2f} MiB, {summary['bake_seconds']:.2f} s"
            + ("" if plan.needs_diffuse else "; no diffuse term (no material needs it)")
        )
        settings.checksum = checksum
        settings.layout_json = json.dumps(layout, sort_keys=True)
        settings.plan_json = json.dumps(plan.to_json(), sort_keys=True)
    return summary


def _layout_of(world, env):
    """The layout of the world's current bake: its settings, else the images' tags."""
    settings = _settings(world)
    if settings is not None and settings.layout_json:
        return json.loads(settings.layout_json)
    for im in env.values():
        text = (datablocks.tag_of(im) or {}).get("layout")
        if text:
            return json.loads(text)
    return None


def _world_layout(world):
    """The layout of the world's current bake (_layout_of), or None when it has no bake."""
    env = baked_images(world)
    return _layout_of(world, env) if env else None


def baked_plan(world):
    """The BakePlan of the world's current bake, or None (no bake, or a linked world: then the
    images' layout tells whether Q was baked, and a plan without Q stands for it)."""
    settings = _settings(world)
    if settings is not None and settings.plan_json:
        return scene_needs.BakePlan.from_json(json.loads(settings.plan_json))
    layout = _world_layout(world)
    if layout is None:
        return None
    if "diffuse" in specs.layout_terms(layout):
        return None  # unknown grid: nothing to compare
    full = scene_needs.plan_bake([])
    return dataclasses.replace(full, diffuse_rough_keep=(), diffuse_r_keep=())


def bake_coverage(scene, world=None, materials=None):
    """Messages saying what the scene's materials need that the world's bake lacks (empty:
    the bake covers them, or there is no bake yet). materials: MaterialParams to check instead
    of the whole scene's (the material panel passes one material's)."""
    world = scene.world if world is None else world
    if world is None:
        return []
    layout = _world_layout(world)
    out = cycles_warnings(scene, layout)
    plan = baked_plan(world)
    if plan is None:
        return out
    mats = scene_materials(scene) if materials is None else materials
    lookup = specs.group_lookup(layout) if layout is not None else scene_needs.DEFAULT_LOOKUP
    return out + scene_needs.uncovered(plan, mats, lights=lookup == "lights", lookup=lookup)


def cycles_warnings(scene, layout):
    """A message when the scene renders with Cycles' SVM and the world's group (for its bake's
    `layout`, None: no bake) needs OSL (compat.OSL_LOOKUPS: rungs 4 and 5 overflow SVM's stack
    and render black). The add-on does not change the user's shading system; it says so here
    instead."""
    if getattr(scene.render, "engine", "") != "CYCLES":
        return []
    if layout is None:
        return []
    lookup = specs.group_lookup(layout)
    if getattr(scene.cycles, "shading_system", False) or not compat.cycles_shading_system_for_group(
        lookup
    ):
        return []
    return [
        "Cycles with SVM renders this world's quality black: turn on Open Shading Language "
        "(Render Properties) or bake with Quality 'Dominant Direction' for Cycles"
    ]


def material_params(material):
    """MaterialParams of the material's Imageworks group nodes (as scene_materials reads)."""
    animated = _animated_paths(material.node_tree) if material.node_tree else set()
    out = []
    for node in imageworks_nodes(material):
        kw = {}
        for attr, sock in SOCKETS.items():
            v = _socket_param(node, sock, animated)
            if v != "default":
                kw[attr] = v
        out.append(scene_needs.MaterialParams(name=f"{material.name}/{node.name}", **kw))
    return out


def connect_node_group(world):
    """Build or re-point the Imageworks IBL node group for this world's bake (world_nodes)."""
    env = baked_images(world)
    layout = _layout_of(world, env)
    if not env or layout is None:
        raise BakeError(f"world {world.name!r} has no bake to connect: bake it first")
    try:
        return world_nodes.connect(layout, env)
    except world_nodes.NodeGroupError as exc:
        raise BakeError(str(exc)) from exc


def _connect(job, summary, connect):
    """After a successful bake: update the node group unless disabled; never fails the bake."""
    settings = _settings(job.world)
    if connect is None:
        connect = settings.update_node_group if settings is not None else True
    if not connect:
        return summary
    try:
        group = connect_node_group(job.world)
        summary["node_group"] = group.name
    except (BakeError, ValueError, KeyError, RuntimeError) as exc:
        summary["node_group_error"] = str(exc)
        if settings is not None:
            settings.status += f"; node group not updated: {exc}"[:500]
    return summary


def bake_world(
    scene, world=None, storage=None, render_size=None, progress=None, wm=None, connect=None
):
    """Bake the scene's world for the scene's materials; returns a summary dict.

    storage: "PACK" | "SAVE" (default: the world's setting, else PACK). Raises
    world.WorldError (no world, unreadable image), BakeError (anything else); on failure the
    previous bake is untouched and the world's status says what went wrong. progress: a
    callable taking one message; without it, background mode prints them to stderr.
    connect: update the Imageworks IBL node group (connect_node_group; default: the world's
    setting, True); a refusal there is reported in summary["node_group_error"], the bake
    itself stands.
    """
    # prepare 3 messages, then one per specular level (at most), M and Q: the bar's range
    n_est = 3 + scene_needs.DEFAULT.specular_levels + 2
    prog = _Progress(wm, n_est, echo=None if progress is None else False)

    def report(msg):
        prog(msg)
        if progress is not None:
            progress(msg)

    try:
        job = prepare(scene, world, storage, render_size, progress=report)
        compute(job, progress=report)
    finally:
        prog.end()
    return _connect(job, apply(job), connect)


# --------------------------------------------------------------------------- bpy classes


class IMAGEWORKS_IBL_WorldSettings(bpy.types.PropertyGroup):
    """Bake options and status of a world (`world.imageworks_ibl`)."""

    storage: EnumProperty(
        name="Store Images",
        description="Where the baked images live",
        items=(
            ("PACK", "Pack into .blend", "Pack the baked images into the .blend file"),
            ("SAVE", "Save beside .blend", "Write OpenEXR files in //imageworks_ibl/"),
        ),
        default="PACK",
    )
    render_width: IntProperty(
        name="Render Width",
        description="Width of the Cycles equirect render for worlds without a usable image",
        default=world_mod.RENDER_SIZE[0],
        min=32,
        max=4096,
    )
    render_samples: IntProperty(
        name="Render Samples",
        description="Cycles samples per pixel of that render (16 keeps a sub-pixel sun)",
        default=world_mod.RENDER_SAMPLES,
        min=1,
        max=4096,
    )
    quality: EnumProperty(
        name="Quality",
        description="How the single-scatter lobe reads the baked environment (issue 4's "
        "quality ladder; error and cost of each: docs/accuracy.md)",
        items=(
            (
                "LOBE",
                "Lobe Levels",
                "The environment prefiltered with the exact lobe per view angle and orientation "
                "at each roughness the materials use (0.15 and up, at most 4 values; a roughness "
                "texture falls back to Lights + Fitted), the lights it does not hold shaded with "
                "the exact BRDF: most accurate; a minute or two of bake and up to about 130 MB "
                "of images per roughness (Cycles: needs Open Shading Language)",
            ),
            (
                "LIGHTS",
                "Lights + Fitted",
                "Up to 4 bright regions (suns, lamps, sky openings) as lights shaded with the "
                "exact BRDF, the rest by six fitted lookups: the default (Cycles: needs "
                "Open Shading Language)",
            ),
            (
                "FITTED",
                "Fitted Lookups",
                "Six lookups per pixel fitted to the exact lobe (Cycles: needs Open Shading "
                "Language)",
            ),
            (
                "DOMINANT",
                "Dominant Direction",
                "One lookup along Frostbite's dominant direction (renders in Cycles' SVM too)",
            ),
            ("REFLECTION", "Split Sum (talk)", "One lookup along the mirror direction"),
        ),
        default="LIGHTS",
    )
    update_node_group: BoolProperty(
        name="Update Node Group",
        description="Point the Imageworks IBL node group at this bake (build it if absent)",
        default=True,
    )
    status: StringProperty(name="Status", default="", options={"HIDDEN"})
    checksum: StringProperty(name="Source Checksum", default="", options={"HIDDEN"})
    layout_json: StringProperty(name="Layout", default="", options={"HIDDEN"})
    plan_json: StringProperty(name="Plan", default="", options={"HIDDEN"})


class IMAGEWORKS_IBL_OT_bake_world(bpy.types.Operator):
    """Bake the environment maps the scene's Imageworks materials need from this world"""

    bl_idname = "imageworks_ibl.bake_world"
    bl_label = "Bake for this world"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return getattr(context, "scene", None) is not None

    def _done(self, out):
        if "node_group_error" in out:
            self.report({"WARNING"}, f"Node group not updated: {out['node_group_error']}")
        self.report(
            {"INFO"},
            f"Baked {len(out['images'])} images ({out['bytes'] / 2**20:.2f} MiB) in "
            f"{out['total_seconds']:.1f} s: {out['plan_summary']}",
        )
        return {"FINISHED"}

    def _error(self, exc):
        if isinstance(exc, world_mod.WorldError):
            self.report({"ERROR"}, str(exc))
        else:
            self.report({"ERROR"}, f"Bake failed, previous bake kept: {exc}")
        return {"CANCELLED"}

    def execute(self, context):
        try:
            out = bake_world(context.scene, wm=context.window_manager)
        except (world_mod.WorldError, BakeError) as exc:
            return self._error(exc)
        return self._done(out)

    # Interactive path (BLENDER_NOTES 5.1): the numpy phase runs on a worker thread that never
    # touches bpy; a window timer polls it, updates the progress bar, and ESC cancels (the
    # thread's result is then dropped, the previous bake stays). Background mode has no event
    # loop, so invoke() falls back to execute() there; this path is not tested headlessly.
    def invoke(self, context, event):
        if bpy.app.background or context.window is None:
            return self.execute(context)
        wm = context.window_manager
        try:
            self._job = prepare(context.scene)
        except (world_mod.WorldError, BakeError) as exc:
            return self._error(exc)
        self._messages = queue.SimpleQueue()
        self._thread = threading.Thread(
            target=compute, args=(self._job, self._messages.put), daemon=True
        )
        self._done_steps = 0
        wm.progress_begin(0, self._job.steps)
        self._thread.start()
        self._timer = wm.event_timer_add(0.1, window=context.window)
        wm.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def _finish(self, context):
        wm = context.window_manager
        wm.event_timer_remove(self._timer)
        wm.progress_end()
        context.workspace.status_text_set(None)

    def modal(self, context, event):
        if event.type == "ESC":
            self._finish(context)
            settings = _settings(self._job.world)
            if settings is not None:
                settings.status = "CANCELLED: previous bake kept"
            self.report({"WARNING"}, "Bake cancelled; the previous bake is unchanged")
            return {"CANCELLED"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        while True:
            try:
                msg = self._messages.get_nowait()
            except queue.Empty:
                break
            self._done_steps += 1
            context.window_manager.progress_update(min(self._done_steps, self._job.steps))
            context.workspace.status_text_set(f"Imageworks IBL: {msg}")
        if self._thread.is_alive():
            return {"RUNNING_MODAL"}
        self._finish(context)
        try:
            out = _connect(self._job, apply(self._job), None)
        except (world_mod.WorldError, BakeError) as exc:
            return self._error(exc)
        return self._done(out)


class IMAGEWORKS_IBL_PT_world(bpy.types.Panel):
    """Imageworks bake in Properties > World"""

    bl_label = "Imageworks IBL"
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "world"

    @classmethod
    def poll(cls, context):
        return getattr(context, "world", None) is not None

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        world = context.world
        settings = getattr(world, PROP_NAME, None)
        if settings is not None:
            col = layout.column()
            col.enabled = world.library is None
            col.prop(settings, "quality")
            col.prop(settings, "storage")
            col.prop(settings, "render_width")
            col.prop(settings, "render_samples")
            col.prop(settings, "update_node_group")
        layout.operator(IMAGEWORKS_IBL_OT_bake_world.bl_idname, icon="WORLD")
        if settings is not None and settings.status:
            icon = "ERROR" if settings.status.startswith("FAILED") else "CHECKMARK"
            layout.label(text=settings.status[:200], icon=icon)
        scene = getattr(context, "scene", None)
        if scene is not None and scene.world == world:
            for msg in bake_coverage(scene, world):
                layout.label(text=msg[:200], icon="ERROR")


classes = (IMAGEWORKS_IBL_WorldSettings, IMAGEWORKS_IBL_OT_bake_world, IMAGEWORKS_IBL_PT_world)
