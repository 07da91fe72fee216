"""Blender properties made from the parameters' one home (:mod:`reeb_addon.core.parameters`).

Preferences, scene settings and operators all declare their parameters
through these functions, so a default or a bound is written once.
"""

from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty

from ..api.rig import SHARED_MODES, WEIGHT_MODES
from ..core.parameters import (BONES_PER_BRANCH, DEFAULT_METHOD, DEFAULT_RERANK, DEFAULT_RIG_MIRROR,
                               DEFAULT_USE_MODIFIERS, LAM, MIN_CHAIN_FRACTION, PRUNE_THRESHOLD, RESOLUTION, TOP_K,
                               WEIGHT_SMOOTHING)


def resolution():
    return IntProperty(name="Resolution", description=RESOLUTION.description, default=int(RESOLUTION.default),
                       min=int(RESOLUTION.minimum), max=int(RESOLUTION.maximum), soft_max=int(RESOLUTION.soft_max))


def prune_threshold():
    return FloatProperty(name="Pruning", description=PRUNE_THRESHOLD.description, default=PRUNE_THRESHOLD.default,
                         min=PRUNE_THRESHOLD.minimum, max=PRUNE_THRESHOLD.maximum, soft_max=PRUNE_THRESHOLD.soft_max,
                         precision=3, subtype="FACTOR")


def lam_auto():
    return BoolProperty(name="Automatic λ", description="Choose the mixture weight from the data "
                        "(Section 5 of the paper)", default=True)


def lam():
    return FloatProperty(name="λ", description=LAM.description, default=LAM.default, min=LAM.minimum,
                         max=LAM.maximum, subtype="FACTOR")


def use_modifiers():
    return BoolProperty(name="Use Modifiers", description="Read the mesh as the viewport shows it, with its "
                        "modifiers (off: the object's own mesh)", default=DEFAULT_USE_MODIFIERS)


def marker_size():
    return FloatProperty(name="Marker Size", description="Size of the endpoint markers (1 = 2% of the object's "
                         "radius)", default=1.0, min=0.01, soft_max=5.0)


def in_renders():
    return BoolProperty(name="Show in Renders", description="Render the skeleton and its markers too (they "
                        "are always drawn in front in the viewport)", default=False)


def method():
    return EnumProperty(name="Method", items=[
        ("fused", "Fused", "Reeb-path profiles, Laplace-Beltrami spectrum and surface distribution together: "
         "ranks whole classes best, and posed characters close to themselves"),
        ("paper", "Paper", "Greedy endpoint correspondence of the paper (Algorithm 2)"),
        ("optimal", "Optimal", "Minimum-cost correspondence with a cost for unmatched endpoints"),
    ], default=DEFAULT_METHOD)


def top_k():
    return IntProperty(name="Results", description=TOP_K.description, default=int(TOP_K.default),
                       min=int(TOP_K.minimum), max=int(TOP_K.soft_max))


def rerank():
    return BoolProperty(name="Re-rank by Neighbours", description="Fused method: re-order the best results by their own "
                        "neighbourhoods (results joined to the query by chains of mutual nearest neighbours "
                        "move up)", default=DEFAULT_RERANK)


def skeleton_parameters() -> dict:
    """The parameters shared by preferences, scene settings and the skeleton operator."""
    return {"resolution": resolution(), "prune_threshold": prune_threshold(), "lam_auto": lam_auto(), "lam": lam(),
            "use_modifiers": use_modifiers(), "marker_size": marker_size(), "in_renders": in_renders()}


def bones_per_branch():
    return IntProperty(name="Bones per Branch", description=BONES_PER_BRANCH.description,
                       default=int(BONES_PER_BRANCH.default), min=int(BONES_PER_BRANCH.minimum),
                       max=int(BONES_PER_BRANCH.maximum), soft_max=int(BONES_PER_BRANCH.soft_max))


def rig_weights():
    return EnumProperty(name="Weights", default="AUTO",
                        items=[(key, label, text) for key, (label, text) in WEIGHT_MODES.items()])


def min_chain_fraction():
    return FloatProperty(name="Minimum Chain", description=MIN_CHAIN_FRACTION.description,
                         default=MIN_CHAIN_FRACTION.default, min=MIN_CHAIN_FRACTION.minimum,
                         max=MIN_CHAIN_FRACTION.maximum, soft_max=MIN_CHAIN_FRACTION.soft_max, precision=3,
                         subtype="FACTOR")


def weight_smoothing():
    return FloatProperty(name="Smooth Weights", description=WEIGHT_SMOOTHING.description,
                         default=WEIGHT_SMOOTHING.default, min=WEIGHT_SMOOTHING.minimum,
                         max=WEIGHT_SMOOTHING.maximum, soft_max=WEIGHT_SMOOTHING.soft_max, precision=3, step=0.1)


def rig_mirror():
    return BoolProperty(name="Mirror (.L/.R)", description="Name the chains paired across the object's local X "
                        "mirror plane .L and .R, with mirrored rolls (X-Axis Mirror, Paste Flipped)",
                        default=DEFAULT_RIG_MIRROR)


def rig_shared():
    return EnumProperty(name="Shared Mesh", default="REFUSE", description="Linked duplicates (objects sharing "
                        "one mesh, so one set of vertex groups)",
                        items=[(key, label, text) for key, (label, text) in SHARED_MODES.items()])


# The rig's settings: the operator's, the preferences' and the sidebar's (one name each, so the
# preferences fill what a script did not set).
RIG_SETTINGS = ("bones_per_branch", "weights", "weight_smoothing", "min_chain_fraction", "mirror")


def rig_parameters() -> dict:
    """The rig's parameters shared by preferences, scene settings and the rig operator."""
    return dict(zip(RIG_SETTINGS, (bones_per_branch(), rig_weights(), weight_smoothing(), min_chain_fraction(),
                                     rig_mirror())))
