"""The rotation helpers live in data_schemas.transforms; this name stays only for rgbd_tracker.py's import.

rgbd_tracker.py is being rewritten: once it imports `data_schemas.transforms.rotation_angle`, delete this file.
"""

from data_schemas.transforms import rotation_angle

__all__ = ["rotation_angle"]
