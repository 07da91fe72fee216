"""A rig from the pruned Reeb skeleton (not in the paper): the bones of an armature along its branches
(``bones``) and skinning weights from its level bands (``weights``). Uses ``mesh`` and ``skeleton``,
beside ``descriptors`` (neither uses the other), never ``search``."""
