"""Shared test set-up: the helpers in this folder (e.g. ``model_file_tools``) are importable by every test."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
