"""numpy/scipy layer: meshes, Laplacians, eigensolver, cache, signatures, analysis.

Nothing here imports Qt, VTK or pyvista: the batch CLI, benchmarks and most tests use it alone.
"""
