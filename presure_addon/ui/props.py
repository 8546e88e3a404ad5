"""Scene settings: the active room and every stage's parameters (one settings object, passed down)."""
import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, PointerProperty

from ..blender import room as rooms
from ..core import noise, surfacing

NOISE_DESCRIPTIONS = {
    "neighbourhood": "A point is noise when the neighbouring beams disagree with its range (default)",
    "histogram": "Thesis method: sparse cells of the XY and XZ histograms are noise",
}
CLUTTER_DESCRIPTIONS = {
    "structure": "Points near the detected floor, ceilings, walls and columns are structure (default)",
    "ball_fretting": "Thesis method: ball-pivoting mesh; surfaces connected to the room's shell are structure",
}


def _items(methods, descriptions):
    return [(m, m.replace("_", " ").capitalize(), descriptions.get(m, "")) for m in methods]


class PRESURE_PG_settings(bpy.types.PropertyGroup):
    room: PointerProperty(name="Room", type=bpy.types.Object, poll=lambda self, obj: rooms.is_room(obj),
                          description="The room the stages work on")
    noise_method: EnumProperty(name="Method", items=_items(noise.METHODS, NOISE_DESCRIPTIONS))
    clutter_method: EnumProperty(name="Method", items=_items(surfacing.METHODS, CLUTTER_DESCRIPTIONS))
    radius: FloatProperty(name="Radius", default=0.0, min=0.0, soft_max=0.5, subtype="DISTANCE", unit="LENGTH",
                          description="Neighbourhood radius for the point stages; 0 = from the point spacing")
    use_asbuilt: BoolProperty(name="As-built Dimensions", description="Assess against measured dimensions")
    asbuilt_length: FloatProperty(name="Length", default=0.0, min=0.0, subtype="DISTANCE", unit="LENGTH")
    asbuilt_width: FloatProperty(name="Width", default=0.0, min=0.0, subtype="DISTANCE", unit="LENGTH")
    asbuilt_height: FloatProperty(name="Height", default=0.0, min=0.0, subtype="DISTANCE", unit="LENGTH")

    def pipeline_params(self):
        """Keyword arguments of the core's PipelineParams."""
        asbuilt = (self.asbuilt_length, self.asbuilt_width, self.asbuilt_height) if self.use_asbuilt else None
        return {"noise_method": self.noise_method, "clutter_method": self.clutter_method,
                "radius": self.radius or None, "asbuilt": asbuilt}


def active_room(context):
    """The chosen room, else the active object's room, else the scene's only room."""
    settings = context.scene.presure
    if rooms.is_room(settings.room) and settings.room.name in context.scene.objects:
        return settings.room
    found = rooms.room_of(context.active_object)
    if found is not None:
        return found
    candidates = rooms.rooms(context.scene)
    return candidates[0] if len(candidates) == 1 else None


CLASSES = (PRESURE_PG_settings,)


def register_properties():
    bpy.types.Scene.presure = PointerProperty(type=PRESURE_PG_settings)


def unregister_properties():
    del bpy.types.Scene.presure
