"""hand_bag tests: make the shared helpers in this folder importable (importlib mode)."""

import os
import sys

sys.path.insert(0, os.path.dirname(__file__))
