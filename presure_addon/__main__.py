"""`python -m presure_addon ...`: the same command line as `blender -b -c presure ...`."""
import os
import sys

from .cli import main

code = main()
if "bpy" in sys.modules:
    # The bpy module of Blender 4.2 can crash while the interpreter shuts down after a glTF export,
    # turning a finished conversion into exit 139; every output is written and closed by now.
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)
sys.exit(code)
