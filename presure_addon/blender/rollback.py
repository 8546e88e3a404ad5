"""Safety net for scene building: data-blocks created inside a failed block are removed again."""
from contextlib import contextmanager

import bpy

_KINDS = ("objects", "meshes", "collections", "node_groups", "materials")  # users before what they use


@contextmanager
def new_data_removed_on_error():
    before = {kind: {block.as_pointer() for block in getattr(bpy.data, kind)} for kind in _KINDS}
    try:
        yield
    except BaseException:
        for kind in _KINDS:
            blocks = getattr(bpy.data, kind)
            for block in [b for b in blocks if b.as_pointer() not in before[kind]]:
                blocks.remove(block)
        raise
