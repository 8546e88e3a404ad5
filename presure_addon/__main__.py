"""`python -m presure_addon ...`: the same command line as `blender -b -c presure ...`."""
import sys

from .cli import main

sys.exit(main())
