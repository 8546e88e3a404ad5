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
    range_noise_base: FloatProperty(name="Range Noise", default=noise.RANGE_NOISE[0], min=0.0001, max=1.0,
                                    subtype="DISTANCE", unit="LENGTH", precision=4,
                                    description="The scanner's range noise (one sigma) at zero range; "
                                                "it grows by Per Metre with each metre of range")
    range_noise_per_metre: FloatProperty(name="Per Metre", default=noise.RANGE_NOISE[1], min=0.0, max=0.1,
                                         precision=4, description="Growth of the range noise per metre of range")
    radius: FloatProperty(name="Ball Radius", default=0.0, min=0.0, soft_max=0.5, subtype="DISTANCE", unit="LENGTH",
                          description="Ball radius rho of ball fretting and of the eq. 5.5 mesh; "
                                      "0 = chosen from the point density and the room size")
    use_asbuilt: BoolProperty(name="As-built Dimensions", description="Assess against measured dimensions")
    asbuilt_length: FloatProperty(name="Length", default=0.0, min=0.0, subtype="DISTANCE", unit="LENGTH")
    asbuilt_width: FloatProperty(name="Width", default=0.0, min=0.0, subtype="DISTANCE", unit="LENGTH")
    asbuilt_height: FloatProperty(name="Height", default=0.0, min=0.0, subtype="DISTANCE", unit="LENGTH")

    def pipeline_params(self):
        """Keyword arguments of the core's PipelineParams."""
        asbuilt = (self.asbuilt_length, self.asbuilt_width, self.asbuilt_height) if self.use_asbuilt else None
        return {"noise_method": self.noise_method, "clutter_method": self.clutter_method,
                "radius": self.radius or None, "asbuilt": asbuilt,
                "range_noise": (self.range_noise_base, self.range_noise_per_metre)}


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
