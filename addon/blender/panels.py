"""Material Properties panel: preset picker, user presets, the model's four inputs."""

from __future__ import annotations

import bpy

from . import operators, properties


class IMAGEWORKS_IBL_PT_material(bpy.types.Panel):
    """Imageworks material inputs in Properties > Material"""

    bl_label = "Imageworks IBL"
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "material"

    @classmethod
    def poll(cls, context):
        mat = getattr(context, "material", None)
        return mat is not None and hasattr(mat, properties.PROP_NAME)

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        mat = context.material
        settings = getattr(mat, properties.PROP_NAME)

        layout.prop(settings, "preset")
        if settings.preset_name:
            preset = properties.PRESETS.get(settings.preset_name)
            if preset is not None:
                col = layout.column(align=True)
                if preset.estimate:
                    col.label(text="Estimate: values not fully sourced", icon="ERROR")
                col.label(text=preset.source[:120], icon="INFO")

        row = layout.row(align=True)
        row.menu(operators.PRESET_MENU, text=operators.IMAGEWORKS_IBL_MT_material_presets.bl_label)
        row.operator(operators.IMAGEWORKS_IBL_OT_material_preset_add.bl_idname, text="", icon="ADD")
        remove = row.operator(
            operators.IMAGEWORKS_IBL_OT_material_preset_add.bl_idname, text="", icon="REMOVE"
        )
        remove.remove_active = True

        col = layout.column()
        col.prop(settings, "reflectivity")
        col.prop(settings, "edgetint")
        col.prop(settings, "albedo")
        col.prop(settings, "roughness")

        if not properties.imageworks_group_nodes(mat):
            layout.label(text="No Imageworks node group: values are stored only", icon="INFO")
            return
        # Issue 5: the world's bake may leave out what this material now needs (e.g. no diffuse
        # term after an all-metal bake): say so instead of rendering it silently without.
        from . import bake_world

        scene = getattr(context, "scene", None)
        if scene is not None:
            params = bake_world.material_params(mat)
            for msg in bake_world.bake_coverage(scene, materials=params):
                layout.label(text=msg[:200], icon="ERROR")


classes = (IMAGEWORKS_IBL_PT_material,)
