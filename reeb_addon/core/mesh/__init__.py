"""Mesh helpers every room above uses: the weld of coincident vertices and the frame hashes that
make one geometry give one descriptor (``weld``), the tuned kernels (``kernels``: the module that says
it is the tuned part), the second core (``threads``) and polygons cut into triangles that lie
within them (``polygons``: fans for convex faces, ear clipping for concave ones). Uses nothing of the package but itself."""
