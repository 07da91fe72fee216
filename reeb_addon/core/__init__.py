"""reeb_addon.core: the method of Mohamed & Ben Hamza (2012) in plain numpy/scipy.

One module per concept of the paper:

* :mod:`.parameters` - the descriptor parameters: defaults, bounds, key (one home for every surface)
* :mod:`.field` - normalized mixture distance (Eqs. 4-13)
* :mod:`.skeleton` - Reeb skeleton from level bands (Algorithm 1), in steps:
  :mod:`.mesh_arrays` (per-mesh arrays), :mod:`.band_graph` (band components and level curves),
  :mod:`.hidden_loops` (cuts for handles a band hides)
* :mod:`.pruning` - removal of non-salient branches (Section 4)
* :mod:`.features` - endpoint features (Section 4.3.1)
* :mod:`.matching` - endpoint correspondence and dissimilarity (Algorithm 2, Eqs. 14-15)
* :mod:`.index` - indexing by endpoint count and ranking (Section 4.1), every method
* :mod:`.fusion` - the fused dissimilarity over the channels of :mod:`.channels`:
  :mod:`.path_profiles` (Reeb paths), :mod:`.spectrum` (Laplace–Beltrami), :mod:`.extrinsic` (SH, D2)
* :mod:`.descriptor` - the pipeline of Algorithm 3 and the descriptor it leaves
* :mod:`.kernels` - the tuned part: the few kernels whose speed decides the skeleton's
* :mod:`.threads`, :mod:`.mesh_build` - the second core, for stages that do not depend on each other
  (``set_threads(1)`` or ``REEB_ADDON_THREADS=1`` keeps everything on the calling thread)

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
from .skeleton.threads import set_threads

__all__ = [
    "DEFAULT_PRUNE_THRESHOLD", "DEFAULT_RESOLUTION", "DescriptorParameters", "DescriptorTable", "FEATURE_NAMES",
    "METHODS", "Ranked", "feature_array", "FusedTable", "ShapeChannels", "fused_dissimilarity",
    "MixtureField", "NODE_BAND", "NODE_JOINT", "NODE_ROOT", "ReebSkeleton", "ShapeAnalysis",
    "ShapeDescriptor", "analyse", "describe", "dissimilarity", "dissimilarity_matrix",
    "endpoint_correspondence", "endpoint_dissimilarity", "endpoint_features", "minimal_enclosing_sphere",
    "mixture_distance", "prune", "rank", "reeb_skeleton", "set_threads",
]
