"""PreSuRe: laser scans of rooms -> labelled, editable, measured as-built models.

This package is both a plain Python package (the pure core, ``python -m
presure_addon``; numpy and scipy only) and a Blender extension. Importing it
never imports bpy: Blender calls register()/unregister(), and only those load
the Blender layer (``blender/`` scene building, ``ui/`` properties, operators,
panels) and the ``presure`` command line command.
"""

_cli_handles = []


def register():
    import bpy

    from .ui import addon

    addon.register()
    if not _cli_handles:
        _cli_handles.append(bpy.utils.register_cli_command("presure", run_cli_command))


def unregister():
    import bpy

    from .ui import addon

    while _cli_handles:
        bpy.utils.unregister_cli_command(_cli_handles.pop())
    addon.unregister()


def run_cli_command(argv):
    """`blender -b -c presure ARGS`: the same CLI as `python -m presure_addon ARGS`."""
    from .cli import main

    try:
        return main(argv, prog="blender --command presure") or 0
    except SystemExit as exit_:  # argparse --help / usage errors
        if exit_.code is None or isinstance(exit_.code, int):
            return exit_.code or 0
        print(exit_.code)
        return 1
