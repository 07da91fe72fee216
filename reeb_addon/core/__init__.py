"""reeb_addon.core: the method of Mohamed & Ben Hamza (2012) in plain numpy/scipy.

One module per concept, in rooms, each using only those below it:

* :mod:`.parameters` - the descriptor parameters: defaults, bounds, key (one home for every surface)
* :mod:`.mesh` - what every room uses on a triangle mesh: :mod:`.mesh.weld` (coincident vertices welded,
  frame hashes, the QEM triangle order: one geometry, one descriptor), :mod:`.mesh.kernels` the tuned
  part, :mod:`.mesh.threads` the second core (``set_threads(1)`` or ``REEB_ADDON_THREADS=1`` keeps
  everything on the calling thread)
* :mod:`.skeleton` - the paper's Algorithm 1, mesh in, skeleton out: :mod:`.skeleton.field` (normalized
  mixture distance, Eqs. 4-13), :mod:`.skeleton.reeb` (the Reeb skeleton from level bands, in steps:
  :mod:`.skeleton.mesh_arrays` with :mod:`.skeleton.mesh_build`, :mod:`.skeleton.band_graph`,
  :mod:`.skeleton.hidden_loops`), :mod:`.skeleton.pruning` (non-salient branches, Section 4)
* :mod:`.descriptors` - what a shape is reduced to: :mod:`.descriptors.features` (Section 4.3.1),
  :mod:`.descriptors.matching` (Algorithm 2, Eqs. 14-15), the fused channels of
  :mod:`.descriptors.channels` (path profiles on :mod:`.descriptors.intrinsic_field`, spectrum, heat
  kernel, SH and D2), :mod:`.descriptors.descriptor` (the pipeline of Algorithm 3)
* :mod:`.rig` - beside the descriptors (not in the paper): :mod:`.rig.bones` (an armature along the
  pruned skeleton), :mod:`.rig.weights` (skinning weights from the bands)
* :mod:`.search` - ranking: :mod:`.search.index` (Section 4.1, every method), :mod:`.search.fusion` (the
  fused dissimilarity on local scales), :mod:`.search.rerank` (optional re-ranking), :mod:`.search.topk`

Nothing here imports bpy.
"""

from .descriptors.descriptor import DEFAULT_RESOLUTION, ShapeAnalysis, ShapeDescriptor, analyse, describe
from .descriptors.features import FEATURE_NAMES, endpoint_features
from .skeleton.field import MixtureField, minimal_enclosing_sphere, mixture_distance
from .descriptors.channels import ShapeChannels
from .search.fusion import FusedTable, fused_dissimilarity
from .search.index import METHODS, DescriptorTable, Ranked, dissimilarity, dissimilarity_matrix, rank
from .descriptors.matching import endpoint_correspondence, endpoint_dissimilarity, feature_array
from .parameters import DEFAULT_PRUNE_THRESHOLD, DescriptorParameters
from .skeleton.pruning import prune
from .skeleton.reeb import NODE_BAND, NODE_JOINT, NODE_ROOT, ReebSkeleton, reeb_skeleton
from .descriptors import spectrum
from .mesh.threads import set_threads

__all__ = [
    "DEFAULT_PRUNE_THRESHOLD", "DEFAULT_RESOLUTION", "DescriptorParameters", "DescriptorTable", "FEATURE_NAMES",
    "METHODS", "Ranked", "feature_array", "FusedTable", "ShapeChannels", "fused_dissimilarity",
    "MixtureField", "NODE_BAND", "NODE_JOINT", "NODE_ROOT", "ReebSkeleton", "ShapeAnalysis",
    "ShapeDescriptor", "analyse", "describe", "dissimilarity", "dissimilarity_matrix",
    "endpoint_correspondence", "endpoint_dissimilarity", "endpoint_features", "minimal_enclosing_sphere",
    "mixture_distance", "prune", "rank", "reeb_skeleton", "set_threads",
]
