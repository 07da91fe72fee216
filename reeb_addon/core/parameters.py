"""The descriptor parameters: one home for their defaults, bounds and key.

Every surface (the core, the descriptor, the index, the Python API, the
preferences and operators, the command line) takes its defaults and bounds
from here, so a value the panel refuses is refused by the CLI too.

:class:`DescriptorParameters` is a frozen dataclass holding one parameter set:

* ``resolution`` R, the number of level bands of Algorithm 1 (the paper uses 22);
* ``prune_threshold``, the share of the surface area under which an endpoint
  branch is removed (Section 4, see :mod:`.skeleton.pruning`);
* ``lam``, the weight λ of the Euclidean term in the mixture distance
  (Eq. 12), or ``None`` to choose it from the data (Section 5);
* ``paper``, the paper's formulas as printed (see :mod:`.skeleton.field`).

:attr:`DescriptorParameters.key` is a stable string naming the set, used as
the key of descriptors in an index and of descriptors cached on objects;
:attr:`DescriptorParameters.signature` is the tuple two descriptors must share
to be compared (``ShapeDescriptor.signature``, the index's ``signature``).

The ranking's own settings live here too: the method (:data:`DEFAULT_METHOD`,
the default of every ``rank`` and search, core included) and the endpoint-count
index tolerance (:func:`check_index_tolerance`, :func:`index_tolerance_for`:
``"auto"`` and "no index" spelled once).

**One value, one key** (:func:`canonical`): real-valued parameters are rounded
to 6 significant digits on the way in. A Blender float property holds a
32-bit float (the panel's 0.01 is 0.009999999776...), which carries 6 decimal
digits exactly (FLT_DIG), so every value a user can type or a panel can show
comes back as the decimal it was: the panel, the API and the command line
make one parameter set, and share one index entry.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

__all__ = ["Bound", "canonical", "RESOLUTION", "PRUNE_THRESHOLD", "LAM", "TOP_K", "INDEX_TOLERANCE", "DescriptorParameters",
           "DEFAULT_RESOLUTION", "DEFAULT_PRUNE_THRESHOLD", "DEFAULT_TOP_K", "DEFAULT_INDEX_TOLERANCE",
           "AUTO_TOLERANCE", "NO_INDEX", "check_index_tolerance", "index_tolerance_for",
           "DEFAULT_METHOD", "PAPER_METHOD", "BONES_PER_BRANCH", "DEFAULT_BONES_PER_BRANCH",
           "MIN_CHAIN_FRACTION", "DEFAULT_MIN_CHAIN_FRACTION", "DEFAULT_RIG_MIRROR", "RERANK_NEIGHBOURS",
           "WEIGHT_SMOOTHING", "DEFAULT_WEIGHT_SMOOTHING",
           "RERANK_WEIGHT", "RERANK_ALPHA", "RERANK_DEPTH", "DEFAULT_RERANK", "DEFAULT_USE_MODIFIERS"]


@dataclass(frozen=True)
class Bound:
    """Default and allowed range of one numeric parameter (``soft_max``: where a UI slider stops)."""

    name: str
    default: float
    minimum: float
    maximum: float
    soft_max: float | None = None
    description: str = ""

    def check(self, value, integer: bool = False):
        """``value`` as int or float, or ValueError naming the parameter and its range."""
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"{self.name} must be a number, got {value!r}") from None
        if integer and (isinstance(value, bool) or not math.isfinite(number) or number != int(number)):
            raise ValueError(f"{self.name} must be a whole number, got {value!r}")
        if not (self.minimum <= number <= self.maximum):
            raise ValueError(f"{self.name} must be between {_fmt(self.minimum)} and {_fmt(self.maximum)}, "
                             f"got {value!r}")
        return int(number) if integer else number


def canonical(x: float) -> float:
    """``x`` rounded to 6 significant digits: a float32 and the float64 of the same typed decimal agree."""
    return float(f"{float(x):.6g}")


def _fmt(x) -> str:
    return str(int(x)) if float(x).is_integer() else str(x)


RESOLUTION = Bound("resolution", 22, 2, 512, 64, "Number of level bands R (the paper uses 22)")
PRUNE_THRESHOLD = Bound("prune threshold", 0.01, 0.0, 1.0, 0.1,
                        "Branches carrying less than this share of the surface area are removed")
LAM = Bound("lambda", 0.5, 0.0, 1.0, None, "Weight of the Euclidean term in the mixture distance")
TOP_K = Bound("number of results", 10, 1, 10_000, 200, "How many of the most similar shapes to list")
INDEX_TOLERANCE = Bound("endpoint tolerance", 2, 0, 1_000, 8,
                        "Shapes whose endpoint count is within this of the query's come first")

# The rig (core/rig/bones.py): bones in each chain, one chain per branch of the pruned skeleton.
BONES_PER_BRANCH = Bound("bones per branch", 3, 1, 64, 8, "Bones in each chain of the rig (a chain per branch)")
# Chains shorter than this share of the skeleton's size (its bounding-box diagonal) get no bones: their
# children hang from the chain they would have hung from, their band from the bones around it.
MIN_CHAIN_FRACTION = Bound("minimum chain length", 0.04, 0.0, 0.5, 0.2,
                           "Branches shorter than this share of the skeleton's size get no bones")
# The rig's heat weights smoothed along the surface (core/rig/smoothing.py): tau, the implicit diffusion step as a
# share of the surface's area; 0, the default, is off. Off because one share of the whole surface is too wide
# for small limbs: at 0.03 (the smallest of 0.001, 0.003, 0.01, 0.03 at which every limb of bench/rig_bend.py
# --choice bends with at most Blender's stretched edges and worst stretch) a turned finger's tip follows its
# bones by 0.20-0.79 of the turn where Blender's heat gives 0.94-0.97 (--follow; docs/BENCHMARKS.md, "Bending").
# Stretch alone cannot choose it: it keeps falling as weights spread and limbs stop following.
WEIGHT_SMOOTHING = Bound("weight smoothing", 0.0, 0.0, 1.0, 0.1,
                         "Smooth the heat weights along the surface (as Weight Paint ▸ Smooth; a share of the "
                         "surface's area, 0: off): gentler joints and fewer stretched edges when a limb turns, "
                         "but small limbs (fingers) follow their bones less")
# Paired chains of a mirror-symmetric shape are named .L/.R (Blender's X-Axis Mirror, Paste Flipped).
DEFAULT_RIG_MIRROR = True

# Re-ranking of the fused method's top results by the neighbourhood graph among them (core/search/rerank.py).
# k, λ and α were chosen leave-one-set-out on the five sets of bench/sets.py (bench/rerank_sets.py,
# docs/BENCHMARKS.md: k 5, λ 0.3, α 0.9 is the choice of four folds of five and at or above "off" on
# every set); on by default, a re-posed or re-exported query's own source staying first (docs/METHOD.md).
RERANK_NEIGHBOURS = Bound("re-ranking neighbours", 5, 1, 20, None,
                          "k of the k-reciprocal neighbour graph the diffusion runs on")
RERANK_WEIGHT = Bound("re-ranking weight", 0.3, 0.0, 1.0, None,
                      "Share of the fused distance in the re-ranked one (the rest: the diffusion's)")
RERANK_ALPHA = Bound("re-ranking spread", 0.9, 0.0, 0.999, None,
                     "How far the diffusion spreads along the graph (Zhou et al. 2004's alpha)")
RERANK_DEPTH = 40                      # how many of the best results are re-ordered; those after them follow by D
DEFAULT_RERANK = True                  # the surfaces' default (API, panel, CLI); core.rank itself ranks plainly

# Objects are read as the artist sees them, as Blender's exporters write them: with their modifiers
# (a half model with a Mirror modifier is the whole model). The default of every operator, the
# preferences, the scene settings and the API; library .blend assets are always read so.
DEFAULT_USE_MODIFIERS = True

DEFAULT_RESOLUTION = int(RESOLUTION.default)
DEFAULT_PRUNE_THRESHOLD = float(PRUNE_THRESHOLD.default)
DEFAULT_TOP_K = int(TOP_K.default)
DEFAULT_INDEX_TOLERANCE = int(INDEX_TOLERANCE.default)
DEFAULT_BONES_PER_BRANCH = int(BONES_PER_BRANCH.default)
DEFAULT_MIN_CHAIN_FRACTION = float(MIN_CHAIN_FRACTION.default)
DEFAULT_WEIGHT_SMOOTHING = float(WEIGHT_SMOOTHING.default)
# The ranking method of every rank and search unless told otherwise: core.rank, the API, the panel and
# the CLI (see core.search.index.METHODS). It needs descriptors with channels, which analyse and describe
# make by default. The paper's Algorithm 2 is PAPER_METHOD: the default of the endpoint-feature functions
# (descriptors.matching), which compare feature arrays and so cannot be fused.
DEFAULT_METHOD = "fused"
PAPER_METHOD = "paper"

# The endpoint-count index tolerance (Section 4.1) takes a whole number >= 0, NO_INDEX or AUTO_TOLERANCE.
AUTO_TOLERANCE = "auto"
NO_INDEX = None
# The command line's and older scripts' spelling of NO_INDEX, read by check_index_tolerance alone so
# commands written with it keep working; nothing passes it further.
_OLD_NO_INDEX = -1


def check_index_tolerance(value) -> int | None | str:
    """``value`` as an index tolerance: a whole number within :data:`INDEX_TOLERANCE`, :data:`NO_INDEX`
    (also given as ``"none"`` or -1) or :data:`AUTO_TOLERANCE`; ValueError naming the range otherwise."""
    if value is NO_INDEX or (isinstance(value, str) and value.strip().lower() == "none"):
        return NO_INDEX
    if isinstance(value, str) and value.strip().lower() == AUTO_TOLERANCE:
        return AUTO_TOLERANCE
    try:
        old = not isinstance(value, bool) and float(value) == _OLD_NO_INDEX
    except (TypeError, ValueError):
        old = False
    return NO_INDEX if old else int(INDEX_TOLERANCE.check(value, integer=True))


def index_tolerance_for(value, method: str) -> int | None:
    """The tolerance a ranking by ``method`` applies (None: no index) for a checked ``value``.

    :data:`AUTO_TOLERANCE` is :data:`DEFAULT_INDEX_TOLERANCE` for the endpoint methods and no index for
    ``"fused"``: a bent arm can change the endpoint count, and the fused channels do not depend on it.
    """
    if value == AUTO_TOLERANCE:
        return NO_INDEX if method == "fused" else DEFAULT_INDEX_TOLERANCE
    return value


@dataclass(frozen=True)
class DescriptorParameters:
    """One parameter set of the descriptor; checked on creation (ValueError with the reason)."""

    resolution: int = DEFAULT_RESOLUTION
    prune_threshold: float = DEFAULT_PRUNE_THRESHOLD
    lam: float | None = None
    paper: bool = False

    def __post_init__(self):
        object.__setattr__(self, "resolution", RESOLUTION.check(self.resolution, integer=True))
        object.__setattr__(self, "prune_threshold", canonical(PRUNE_THRESHOLD.check(self.prune_threshold)))
        if self.lam is not None:
            object.__setattr__(self, "lam", canonical(LAM.check(self.lam)))
        object.__setattr__(self, "paper", bool(self.paper))

    @property
    def refine_loops(self) -> bool:
        """Hidden-loop refinement is ours, not the paper's: on except in paper mode."""
        return not self.paper

    @property
    def signature(self) -> tuple:
        """``ShapeDescriptor.signature`` of the descriptors this set makes."""
        return signature(self.resolution, self.prune_threshold, self.lam, self.paper, self.refine_loops)

    @property
    def key(self) -> str:
        """A stable name of this set, e.g. ``"R22-p0.01-lauto"`` (``-paper`` appended in paper mode)."""
        lam = "auto" if self.lam is None else repr(canonical(self.lam))
        return f"R{self.resolution}-p{canonical(self.prune_threshold)!r}-l{lam}" + ("-paper" if self.paper else "")


def signature(resolution, prune_threshold, lam, paper, refine_loops) -> tuple:
    """The settings two descriptors must share to be compared (``lam`` None: chosen from the data)."""
    return (int(resolution), canonical(prune_threshold),
            "auto" if lam is None else canonical(lam), bool(paper), bool(refine_loops))
