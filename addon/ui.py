"""Render-properties panels, shown only when Many Lights is the render engine."""
import bpy

from .properties import is_auto, last_choice

AUTO_SWITCHES = {"light_budget": "use_auto_lights", "indirect_fraction": "use_auto_indirect_fraction",
                 "clamp": "use_auto_clamp", "compensation": "use_auto_compensation",
                 "glossy_samples": "use_auto_glossy_samples",
                 "glossy_max_samples": "use_auto_glossy_max_samples", "samples": "use_auto_samples"}

ENGINE = "MANYLIGHTS"
# Blender's own panels that make sense for this engine (output, dimensions, colour management,
# light and camera data, material and world surfaces); we add our engine to them and take it away.
_BORROWED_FROM = ("BLENDER_RENDER",)
_BORROWED_NAMES = ("EEVEE_MATERIAL_PT_context_material", "EEVEE_MATERIAL_PT_surface",
                   "EEVEE_WORLD_PT_surface",
                   "DATA_PT_EEVEE_light", "DATA_PT_spot")
_borrowed = []


class _Panel:
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "render"
    COMPAT_ENGINES = {ENGINE}

    @classmethod
    def poll(cls, context):
        return context.engine in cls.COMPAT_ENGINES


class RENDER_PT_manylights(_Panel, bpy.types.Panel):
    bl_label = "Many Lights"

    def draw(self, context):
        s = context.scene.manylights
        layout = self.layout
        layout.use_property_split = True
        layout.prop(s, "method")
        _auto_row(layout, s, "light_budget")
        layout.prop(s, "bounces")
        layout.prop(s, "glossy_bounces")
        _auto_row(layout, s, "glossy_samples")
        _auto_row(layout, s, "glossy_max_samples")
        _auto_row(layout, s, "indirect_fraction")
        _auto_row(layout, s, "clamp")
        _auto_row(layout, s, "compensation")
        _auto_row(layout, s, "samples")
        layout.prop(s, "seed")
        chosen = last_choice.get(context.scene.name)
        if chosen:
            box = layout.box()
            box.label(text="Chosen in the last render:")
            for text in chosen_lines(chosen):
                box.label(text=text)


_NAMES = {"method": "Method", "lights": "Light Budget", "indirect_fraction": "Indirect Share",
          "clamp": "Clamp (median)", "compensation": "Bias Compensation",
          "glossy_samples": "Glossy Samples", "glossy_max_samples": "Most Glossy Samples",
          "samples": "Gather Samples", "method_reason": "Because"}


def chosen_lines(chosen: dict) -> list[str]:
    """'Light Budget: 300,000' and the like, for what the automatic mode chose."""
    out = []
    for key, value in chosen.items():
        if isinstance(value, float):
            value = f"{value:.3g}"
        elif isinstance(value, int):
            value = f"{value:,}"
        out.append(f"{_NAMES.get(key, key)}: {value}")
    return out


def _auto_row(layout, s, prop):
    """The value, greyed out while it is automatic, and an Auto button showing and flipping that."""
    auto = is_auto(s, AUTO_SWITCHES[prop], prop)
    row = layout.row(align=True)
    sub = row.row(align=True)
    sub.active = not auto
    sub.prop(s, prop)
    op = row.operator(MANYLIGHTS_OT_toggle_auto.bl_idname, text="", icon="AUTO", depress=auto)
    op.setting = prop


class MANYLIGHTS_OT_toggle_auto(bpy.types.Operator):
    """Let Many Lights choose this setting from the scene, or use the value beside it"""
    bl_idname = "manylights.toggle_auto"
    bl_label = "Automatic"
    bl_options = {"REGISTER", "UNDO", "INTERNAL"}
    setting: bpy.props.StringProperty()

    def execute(self, context):
        s = context.scene.manylights
        switch = AUTO_SWITCHES.get(self.setting)
        if switch is None:
            return {"CANCELLED"}
        setattr(s, switch, not is_auto(s, switch, self.setting))
        return {"FINISHED"}


class RENDER_PT_manylights_lightcuts(_Panel, bpy.types.Panel):
    bl_label = "Lightcuts"
    bl_parent_id = "RENDER_PT_manylights"

    @classmethod
    def poll(cls, context):
        return super().poll(context) and context.scene.manylights.method in {"auto", "lightcuts", "mdlc"}

    def draw(self, context):
        s = context.scene.manylights
        self.layout.use_property_split = True
        self.layout.prop(s, "threshold")
        self.layout.prop(s, "max_cut")


class RENDER_PT_manylights_mrcs(_Panel, bpy.types.Panel):
    bl_label = "Row-Column Sampling"
    bl_parent_id = "RENDER_PT_manylights"

    @classmethod
    def poll(cls, context):
        return super().poll(context) and context.scene.manylights.method == "mrcs"

    def draw(self, context):
        s = context.scene.manylights
        self.layout.use_property_split = True
        self.layout.prop(s, "rows")
        self.layout.prop(s, "columns")


classes = (MANYLIGHTS_OT_toggle_auto, RENDER_PT_manylights, RENDER_PT_manylights_lightcuts,
           RENDER_PT_manylights_mrcs)


def register():
    for c in classes:
        bpy.utils.register_class(c)
    for name in dir(bpy.types):
        panel = getattr(bpy.types, name, None)
        engines = getattr(panel, "COMPAT_ENGINES", None)
        if not isinstance(engines, set) or ENGINE in engines:
            continue
        if name in _BORROWED_NAMES or engines.intersection(_BORROWED_FROM):
            engines.add(ENGINE)
            _borrowed.append(panel)


def unregister():
    for panel in _borrowed:
        panel.COMPAT_ENGINES.discard(ENGINE)
    _borrowed.clear()
    for c in reversed(classes):
        bpy.utils.unregister_class(c)
