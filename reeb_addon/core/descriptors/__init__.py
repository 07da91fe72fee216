"""What a shape is reduced to: the paper's endpoint features (Section 4.3.1) and their
correspondence and dissimilarity (Algorithm 2, Eqs. 14-15, ``matching``), and the fused
search's channels (path profiles, Laplace-Beltrami spectrum, heat-kernel signatures, SH and D2),
each with its own distance; ``descriptor`` runs the pipeline. Uses ``mesh`` and ``skeleton``, never ``rig`` or ``search``."""
