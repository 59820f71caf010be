"""Every Blender 4.2-vs-5.0 difference this extension depends on, in one table (BLENDER_NOTES 2.2).

Code elsewhere calls these helpers instead of branching on bpy.app.version.
"""

from __future__ import annotations

import bpy

V5 = bpy.app.version >= (5, 0, 0)

#: item -> (4.2.x value, 5.0.x value)
TABLE = {
    "eevee_engine": ("BLENDER_EEVEE_NEXT", "BLENDER_EEVEE"),
    # 4.2: new materials/worlds have no node tree (use_nodes = True creates it); 5.0: they have
    # one and touching use_nodes raises a DeprecationWarning.
    "new_id_has_tree": (False, True),
    # 4.2 cannot nest interface panels (one level only); 5.0 can.
    "nested_panels": (False, True),
    # Cycles' SVM stack (255 floats): 5.0.1 fits the Imageworks group, 4.2.23 reports "out of SVM
    # stack space" for it and renders the material black, so Cycles renders of the group need
    # OSL there (measured by tests/test_probe_blender.py, docs/blender_versions.md).
    "cycles_group_needs_osl": (True, False),
}


def value(item):
    """The running version's value of a TABLE item."""
    return TABLE[item][1 if V5 else 0]


def eevee_engine():
    """The Eevee render engine id."""
    return value("eevee_engine")


def ensure_tree(idblock):
    """The node tree of a Material or World, created the way this Blender version wants."""
    if idblock.node_tree is None:
        idblock.use_nodes = True
    return idblock.node_tree


#: Rungs whose group does not fit Cycles' SVM stack on any version ("out of SVM stack space",
#: renders black; bpy 5.0.1, tests/test_probe_blender.py): rung 4 with its six lookups per
#: row and rung 5 with its lights and their gates. Rung 6 (lobe levels and the same lights) is
#: taken to need it too (not measured on SVM).
OSL_LOOKUPS = ("fitted", "lights", "lobe")


def cycles_shading_system_for_group(lookup=None):
    """Value for `scene.cycles.shading_system` (True = OSL) that renders the Imageworks group
    built with `lookup` (node_groups.imageworks_ibl.LOOKUPS; None: its DEFAULT_LOOKUP)."""
    if lookup is None:
        from .specs import package

        lookup = package().imageworks_ibl.DEFAULT_LOOKUP
    return bool(value("cycles_group_needs_osl") or lookup in OSL_LOOKUPS)


def set_engine(scene, engine):
    """'eevee' or 'cycles' -> scene.render.engine (raises ValueError for anything else)."""
    ids = {"eevee": eevee_engine(), "cycles": "CYCLES"}
    if engine not in ids:
        raise ValueError(f"unknown engine {engine!r}: use 'eevee' or 'cycles'")
    scene.render.engine = ids[engine]
