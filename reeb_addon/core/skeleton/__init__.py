"""The paper's Algorithm 1, mesh in, Reeb skeleton out: the normalized mixture distance
(Eqs. 4-13, ``field``), the level bands and their pieces (``mesh_arrays`` with ``mesh_build``,
``band_graph``, ``hidden_loops``), the skeleton and its pruning (``reeb``, ``pruning``). Uses
``mesh`` (the weld and tuned kernels below every room), nothing of ``descriptors``, ``rig`` or ``search``."""
