"""The paper's Algorithm 1, mesh in, Reeb skeleton out: the normalized mixture distance
(Eqs. 4-13, ``field``), the level bands and their pieces (``mesh_arrays``, ``band_graph``,
``hidden_loops``), the skeleton and its pruning (``reeb``, ``pruning``); the tuned kernels
they share (``kernels``, ``threads``), the weld of coincident vertices, and the rig built on
the skeleton (``rig``). Uses nothing of ``descriptors`` or ``search``."""
