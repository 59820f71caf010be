"""Headless probe renders of the Imageworks node group (issue 4; scene in scene.py).

render_probe(bake, material, size, engine, out) builds the images and node group from an
environment bake (the env-bake contract), the probe scene, renders and returns the EXR pixels
(H, W, 4) float32, row 0 = top. run_cli(args) is `python -m addon probe`.
"""

from __future__ import annotations

import os

import bpy

from ..core import exr, node_images
from ..core.env.bake import DEFAULT_LIGHTS
from . import images as bl_images
from . import nodes, scene
from .specs import package

GROUP_PARAMS = ("Base Color", "Reflectivity", "Edge Tint", "Roughness")


def group_for_bake(bake, variant="improved", specular_sampling="atlas", lookup=None):
    """(node group, numpy images, layout, spec graph) for an environment bake."""
    arrays, layout = node_images.node_images(bake, specular_sampling=specular_sampling)
    graph = package().imageworks_ibl.build(layout, variant=variant, lookup=lookup)
    group = nodes.build(graph, bl_images.images_from_arrays(arrays))
    return group, arrays, layout, graph


def numpy_color(graph, arrays, params, normals):
    """The group's Color (P, 4) evaluated in numpy (node_groups._eval) at normals (P, 3), viewed
    along +y as in the probe; params: {socket name: scalar or (3,) tuple}. What a probe render
    of the group is checked against (tests/test_probe_blender.py, `bench nodegroup`)."""
    import numpy as np

    from node_groups import _eval

    view = np.broadcast_to([0.0, -1.0, 0.0], normals.shape)
    inputs = {
        k: (np.broadcast_to(v, normals.shape) if isinstance(v, tuple) else np.full(len(normals), v))
        for k, v in params.items()
    }
    geometry = {"Normal": normals, "Incoming": view, "Position": normals}
    return _eval.evaluate(graph, inputs, geometry, arrays)["Color"]


def material_with_group(group, params):
    """A material whose surface is the group's Shader; params: {socket name: value}."""
    from . import compat

    mat = bpy.data.materials.new("IW probe material")
    tree = compat.ensure_tree(mat)
    tree.nodes.clear()
    out = tree.nodes.new("ShaderNodeOutputMaterial")
    gn = tree.nodes.new("ShaderNodeGroup")
    gn.node_tree = group
    _set_inputs(gn, params)
    tree.links.new(gn.outputs["Shader"], out.inputs["Surface"])
    return mat


def _set_inputs(group_node, params):
    for name, value in params.items():
        sock = group_node.inputs[name]
        if isinstance(value, (tuple, list)):
            sock.default_value = (*[float(v) for v in value][:3], 1.0)
        else:
            sock.default_value = float(value)


class ProbeScene:
    """One probe scene for one bake; render() re-renders it with new material parameters.

    Changing only the group node's input values keeps the shader (no recompile), so a sweep over
    materials costs one compile per bake.
    """

    def __init__(
        self,
        bake,
        size,
        engine,
        samples=1,
        hdri=None,
        variant="improved",
        specular_sampling="atlas",
        lookup=None,
    ):
        self.scene = scene.reset()
        self.group, self.arrays, self.layout, self.graph = group_for_bake(
            bake, variant, specular_sampling, lookup
        )
        self.material = material_with_group(self.group, {})
        scene.add_sphere(self.scene, self.material)
        scene.add_camera(self.scene)
        world_image = bpy.data.images.load(os.path.abspath(hdri)) if hdri else None
        scene.set_world(self.scene, world_image)
        scene.configure_render(
            self.scene,
            size,
            engine,
            samples,
            package().imageworks_ibl.resolve_lookup(lookup, self.layout),
        )

    def render(self, params, out):
        gn = next(n for n in self.material.node_tree.nodes if n.bl_idname == "ShaderNodeGroup")
        _set_inputs(gn, params)
        scene.render(self.scene, os.path.abspath(out))
        return exr.read_exr(os.path.abspath(out))


def render_probe(
    bake,
    params,
    size,
    engine,
    out,
    variant="improved",
    samples=1,
    hdri=None,
    specular_sampling="atlas",
    lookup=None,
):
    probe = ProbeScene(bake, size, engine, samples, hdri, variant, specular_sampling, lookup)
    return probe.render(params, out), probe.arrays, probe.graph


#: Lights extracted for the "lights" lookup (rung 5).
LIGHTS_MAX = DEFAULT_LIGHTS


def bake_from_hdri(path, progress=None, lights=None, lobe_rough=()):
    """The environment bake (addon/core/env/bake.py, issue 3) of an HDRI file; lights=True
    extracts the lights (rung 5: EnvConfig.lights_max = LIGHTS_MAX); None: when the default
    rung shades them (imageworks_ibl.DEFAULT_LOOKUP == "lights"). lobe_rough: rung 6's rows
    (EnvConfig.lobe_rough; they extract the lights too)."""
    from ..core.env import bake as env_bake

    if lights is None:
        lights = package().imageworks_ibl.DEFAULT_LOOKUP == "lights"
    lights = lights or bool(lobe_rough)
    cfg = env_bake.EnvConfig(
        lights_max=LIGHTS_MAX if lights else 0, lobe_rough=tuple(float(r) for r in lobe_rough)
    )
    return env_bake.bake_environment(path, cfg, progress=progress)


def run_cli(args):
    from ..cli import progress

    progress(f"baking the environment of {args.hdri}")
    lookup = getattr(args, "lookup", None) or package().imageworks_ibl.DEFAULT_LOOKUP
    lobe = (args.roughness,) if lookup == "lobe" else ()
    bake = bake_from_hdri(args.hdri, progress, lights=lookup == "lights", lobe_rough=lobe)
    params = {
        "Base Color": args.albedo,
        "Reflectivity": args.reflectivity,
        "Edge Tint": args.edgetint,
        "Roughness": args.roughness,
    }
    progress(f"rendering the probe with {args.engine} at {args.size} px")
    pixels, _, _ = render_probe(
        bake,
        params,
        args.size,
        args.engine,
        args.out,
        args.variant,
        args.samples,
        args.hdri,
        lookup=lookup,
    )
    a = pixels[..., 3] > 0.5
    print(f"wrote {args.out}: {args.size}x{args.size}, mean radiance {pixels[a, :3].mean():.5g}")
    return 0
