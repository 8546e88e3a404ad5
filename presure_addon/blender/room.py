"""The room: one collection per room holding a control empty and everything built for it.

The room empty carries plain custom properties (so they survive save/reopen and
travel into glTF extras): ``presure_room`` (marks the room; its value is the room's name, which is
the room empty's object name, copied before each export), ``height`` (metres,
highest ceiling above the floor), ``height_2``... (lower ceiling levels),
``floor_z`` and the facility data ``usage``, ``occupancy``, ``notes``.
Scans, stage results and model parts are parented to it, so moving it moves
the whole room.
"""
import bpy

FACILITY_DEFAULTS = {"usage": "", "occupancy": 0, "notes": ""}


def new_room(name, parent_collection):
    """A new room collection (under `parent_collection`) with its room empty."""
    collection = bpy.data.collections.new(name)
    parent_collection.children.link(collection)
    room = bpy.data.objects.new(collection.name, None)
    room.empty_display_type, room.empty_display_size = "CUBE", 0.25
    collection.objects.link(room)
    room["presure_room"] = collection.name
    for key, value in FACILITY_DEFAULTS.items():
        room[key] = value
    set_level_heights(room, [0.0])
    room["floor_z"] = 0.0
    return room


def sync_name(room):
    """The room's one name is its object's name (what the outliner and the panel edit); every export
    uses it, and the presure_room property, which travels into glTF extras, is kept equal to it."""
    room["presure_room"] = room.name
    return room.name


def is_room(obj):
    return obj is not None and obj.type == "EMPTY" and "presure_room" in obj


def rooms(scene):
    return [obj for obj in scene.objects if is_room(obj)]


def collection_of(room):
    return room.users_collection[0]


def room_of(obj):
    """The room `obj` belongs to (itself, or its room collection's empty), else None."""
    if obj is None:
        return None
    if is_room(obj):
        return obj
    for collection in obj.users_collection:
        found = next((o for o in collection.objects if is_room(o)), None)
        if found:
            return found
    return None


def parts(room, key):
    """Objects of the room's collection having custom property `key`."""
    return [obj for obj in collection_of(room).objects if key in obj]


def wall_object(room, index):
    """The room's wall object whose ``presure_wall`` is `index`, or None."""
    return next((w for w in parts(room, "presure_wall") if w["presure_wall"] == index), None)


# On the room: False when the scan saw no ceiling. No ceiling surface is built, and the walls stand
# to the level property "height", the highest wall point seen (their top, not the room's height).
CEILING_SEEN_KEY = "presure_ceiling_seen"


def level_key(level):
    """Room property holding ceiling level `level`'s height (0 = highest ceiling)."""
    return "height" if level == 0 else f"height_{level + 1}"


def level_heights(room):
    heights, level = [], 0
    while level_key(level) in room:
        heights.append(room[level_key(level)])
        level += 1
    return heights


def set_level_heights(room, heights):
    """One property per ceiling level (highest first); stale lower levels are removed."""
    for level in range(len(heights), len(level_heights(room))):
        del room[level_key(level)]
    for level, height in enumerate(heights):
        key = level_key(level)
        room[key] = float(height)
        room.id_properties_ui(key).update(min=0.0, soft_max=10.0, subtype="DISTANCE",
                                          description=f"Ceiling level {level + 1} above the floor (m)")
    room.update_tag()


def set_height(room, height, level=0):
    """Change a ceiling level's height from Python; drivers read it on the next update."""
    room[level_key(level)] = float(height)
    room.update_tag()  # custom properties do not tag the depsgraph themselves


def remove_objects(objects):
    for obj in objects:
        data = obj.data
        bpy.data.objects.remove(obj)
        if data is not None and data.users == 0:
            if isinstance(data, bpy.types.Mesh):
                bpy.data.meshes.remove(data)
