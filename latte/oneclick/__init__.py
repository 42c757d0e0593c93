"""One-click boxes: grow the clicked point's cluster, then fit a tight oriented box.

One module per step: :mod:`~latte.oneclick.index` (the frame's points and KD-trees),
:mod:`~latte.oneclick.cluster` (DBSCAN-semantics growth from the click),
:mod:`~latte.oneclick.lshape` (the L-shape heading), :mod:`~latte.oneclick.shape` (the class a
shape shows), :mod:`~latte.oneclick.boxfit` (completion from size priors),
:mod:`~latte.oneclick.window` (the merged / sparse vehicle repair) and
:mod:`~latte.oneclick.policy` (how they make one box; :mod:`latte.proposals` makes one for every
object of a frame the same way); every threshold is a field of
:class:`~latte.oneclick.config.OneClickConfig`, the one config a frame index carries.
"""

from latte.oneclick.boxfit import fit_box
from latte.oneclick.cluster import grow_cluster
from latte.oneclick.config import SIZE_PRIORS, NoObjectError, OneClickConfig
from latte.oneclick.index import FrameIndex
from latte.oneclick.lshape import fit_yaw
from latte.oneclick.policy import OneClickResult, one_click
from latte.oneclick.shape import guess_shape_class
from latte.oneclick.window import best_window


def warm_up() -> None:
    """Compile (or load from numba's cache) one-click's compiled kernels: the heading search
    (:mod:`~latte.oneclick.boxfit`), cluster growth (:mod:`~latte.oneclick.growth`), the footprint
    counts of the repair (:mod:`~latte.oneclick.window`) and the points-in-a-box queries
    (:mod:`~latte.oneclick.boxquery`)."""
    from latte.oneclick import backdrop, boxquery, growth, lshape, window

    backdrop.warm_up()
    lshape.warm_up()
    boxquery.warm_up()
    growth.warm_up()
    window.warm_up()


__all__ = ["SIZE_PRIORS", "FrameIndex", "NoObjectError", "OneClickConfig", "OneClickResult", "best_window",
           "fit_box", "fit_yaw", "grow_cluster", "guess_shape_class", "one_click", "warm_up"]
