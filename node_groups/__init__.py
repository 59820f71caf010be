"""Bpy-free node-group specifications, one file per group (the single source of truth).

Each module defines NAME, VERSION and build(...) -> _spec.Graph. `addon/blender/nodes.py`
realises a Graph in Blender (get-or-create by name, version stamp, rebuilt when stale);
`_eval.evaluate` interprets the same Graph with numpy (tests compare the two, and the numpy
evaluation with the core's split-integral model). Nothing here imports bpy or addon.core.

  imageworks_ibl   the material (issue 4)
  channel          per-colour-channel E_F, F_ms, D0
  bilerp           bilinear blend of four Closest taps
  lut_taps         tap coordinates in a node-centred table
  equirect_taps    tap coordinates in an equirect atlas tile, and the equirect UV
  light            one extracted light through the exact single-scatter BRDF (rung 5)
"""

from . import bilerp, channel, equirect_taps, imageworks_ibl, light, lut_taps  # noqa: F401
