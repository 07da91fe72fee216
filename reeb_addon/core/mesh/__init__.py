"""Mesh helpers every room above uses: the weld of coincident vertices and the frame hashes that
make one geometry give one descriptor (``weld``), the tuned kernels (``kernels``: the module that says
it is the tuned part) and the second core (``threads``). Uses nothing of the package but itself."""
