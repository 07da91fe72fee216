"""Comparing and ranking descriptors: the indexed table of the paper's method (Section 4.1,
``index``), the fused dissimilarity on the library's local scales (``fusion``), the optional
re-ranking by the results' neighbourhoods (``rerank``) and the bounded top-k selection they share
(``topk``). Uses ``descriptors``, ``skeleton`` and ``mesh``; never ``rig``."""
