"""SceneVGGT: memory-efficient, temporally coherent semantic SLAM on VGGT, over MCAP recordings."""

__version__ = "0.1.0"
