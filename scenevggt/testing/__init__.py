"""Helpers for tests and benchmarks only: scenes with exact ground truth, oracle geometry, stress weights.

Why a package of its own: the library never needs them at run time, so nothing in `scenevggt` (outside this
package), `converters`, `recorders` or `data_schemas` imports it (tests/test_architecture.py checks that).
    toy_scene        a ray-cast RGB-D room, frames in memory with exact poses (geometry tests)
    oracle_geometry  BlockGeometry from ground-truth poses and depth (the semantic stage on its own)
    oracle_pipeline  a Pipeline of oracle geometry + the real semantic stage (semantics benchmarks)
    stress_init      random weights that make every VGGT parameter move the outputs (model tests)
"""
